"""uavswarm.learning.env.pettingzoo_view: the per-agent task as a PettingZoo ``ParallelEnv``.

One scene at a time (a core of one environment, ``EnvConfig.mode="agents"``): agents ``uav_0`` ..
``uav_{N-1}``, each observing its own ``[obs]`` vector and acting with its own ``[D (+1)]``
displacement; every agent gets the team's reward. ``infos[agent]["position"]`` holds the UAV's
position after ``reset`` and after each step; ``state()`` is the global state (the central closed
loop's critic observation). An episode ends for all agents at once (a failed epoch, or the horizon),
and ``agents`` is then empty until the next ``reset``. Made by :func:`uavswarm.parallel_env`.
"""

from __future__ import annotations

import numpy as np
import torch
from gymnasium import spaces
from pettingzoo import ParallelEnv

from uavswarm.learning.env.config import EnvConfig
from uavswarm.learning.env.core import SwarmEnvCore

__all__ = ["SwarmParallelEnv"]


class SwarmParallelEnv(ParallelEnv):
    """PettingZoo's parallel API over the batched core (see the module docstring)."""

    metadata = {"name": "uavswarm_agents_v0", "render_modes": [], "is_parallelizable": True}

    def __init__(self, cfg: EnvConfig):
        if cfg.mode != "agents" or cfg.num_envs != 1:
            raise ValueError(
                "SwarmParallelEnv needs EnvConfig(mode='agents', num_envs=1), "
                f"got mode={cfg.mode!r}, num_envs={cfg.num_envs}"
            )
        self.cfg = cfg
        self.core = SwarmEnvCore(cfg)
        self.possible_agents = [f"uav_{i}" for i in range(self.core.n)]
        self.agents: list[str] = []
        dims = self.core.obs_dims
        self._obs_space = spaces.Box(-np.inf, np.inf, (dims["policy"],), np.float32)
        self._act_space = spaces.Box(-1.0, 1.0, self.core.action_shape[1:], np.float32)
        self.state_space = spaces.Box(-np.inf, np.inf, (dims["state"],), np.float32)
        self.render_mode = None
        self._state = None

    def observation_space(self, agent: str) -> spaces.Box:
        return self._obs_space

    def action_space(self, agent: str) -> spaces.Box:
        return self._act_space

    def _observe(self) -> dict[str, np.ndarray]:
        obs = self.core.observations()
        self._state = obs["state"][0, 0].cpu().numpy().astype(np.float32)
        pol = obs["policy"][0].cpu().numpy().astype(np.float32)
        return {a: pol[i] for i, a in enumerate(self.possible_agents)}

    def _infos(self, extra: dict | None = None) -> dict[str, dict]:
        pos = self.core.pos[0].cpu().numpy().astype(np.float64)
        return {a: {"position": pos[i].copy(), **(extra or {})} for i, a in enumerate(self.possible_agents)}

    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self.core.seed(int(seed))
        self.core.reset()
        self.agents = list(self.possible_agents)
        return self._observe(), self._infos()

    def step(self, actions: dict):
        if not self.agents:
            raise RuntimeError("the episode is over: call reset() first")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"actions: every live agent acts each step; missing {missing}")
        act = np.stack([np.asarray(actions[a], dtype=np.float32).reshape(self._act_space.shape) for a in self.agents])
        reward, term, trunc, info = self.core.step(torch.as_tensor(act, device=self.core.device).unsqueeze(0))
        r, te, tr = float(reward[0]), bool(term[0]), bool(trunc[0])
        obs = self._observe()
        extra = {"fitness": float(info["fitness"][0]), "violation": bool(info["violation"][0])}
        infos = self._infos(extra)
        agents = self.agents
        if te or tr:
            self.agents = []
        return (
            {a: obs[a] for a in agents},
            {a: r for a in agents},
            {a: te for a in agents},
            {a: tr for a in agents},
            {a: infos[a] for a in agents},
        )

    def state(self) -> np.ndarray:
        if self._state is None:
            raise RuntimeError("state(): call reset() first")
        return self._state

    def render(self):  # no rendering: the positions are in infos
        return None

    def close(self) -> None:
        return None
