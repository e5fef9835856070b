"""uavswarm.learning.env.sb3_view: the centralised task as a stable-baselines3 ``VecEnv`` (the ``sb3`` extra).

E swarms stepped at once by the batched core (``EnvConfig.mode`` "epoch" or "timeslot"), numpy in
and out as SB3 expects: observations [E, obs] (the ``policy`` group), rewards [E], dones [E], one
info dict per swarm. A finished swarm is reset inside ``step_wait`` (SB3's convention): its last
observation is in ``infos[i]["terminal_observation"]`` and a time-out sets
``infos[i]["TimeLimit.truncated"]``. ``seed(s)`` takes effect at the next ``reset``, as in SB3.
Made by :func:`uavswarm.sb3_vec_env`.
"""

from __future__ import annotations

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from uavswarm.learning.env.config import EnvConfig
from uavswarm.learning.env.core import SwarmEnvCore

__all__ = ["SwarmSB3VecEnv"]


class SwarmSB3VecEnv(VecEnv):
    """stable-baselines3's ``VecEnv`` over the batched core (see the module docstring)."""

    render_mode = None

    def __init__(self, cfg: EnvConfig):
        if cfg.mode == "agents":
            raise ValueError(
                "SwarmSB3VecEnv is the centralised task: EnvConfig.mode 'epoch' or 'timeslot', not 'agents'"
            )
        self.core = SwarmEnvCore(cfg)
        self.cfg = cfg
        obs = spaces.Box(-np.inf, np.inf, (self.core.obs_dims["policy"],), np.float32)
        act = spaces.Box(-1.0, 1.0, (self.core.num_actions,), np.float32)
        super().__init__(cfg.num_envs, obs, act)
        self._actions: torch.Tensor | None = None
        self._seed: int | None = None

    def _obs(self) -> np.ndarray:
        return self.core.observations()["policy"].cpu().numpy().astype(np.float32)

    def reset(self) -> np.ndarray:
        if self._seed is not None:
            self.core.seed(self._seed)
            self._seed = None
        self.core.reset()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return self._obs()

    def step_async(self, actions: np.ndarray) -> None:
        a = np.asarray(actions, dtype=np.float32).reshape(self.num_envs, -1)
        self._actions = torch.as_tensor(a, device=self.core.device)

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async()")
        reward, term, trunc, info = self.core.step(self._actions)
        self._actions = None
        done = (term | trunc).cpu().numpy()
        final = self._obs()
        fitness, violation = info["fitness"].cpu().numpy(), info["violation"].cpu().numpy()
        trunc = trunc.cpu().numpy()
        infos = [{"fitness": float(fitness[i]), "violation": bool(violation[i])} for i in range(self.num_envs)]
        ids = np.flatnonzero(done)
        if ids.size:
            for i in ids:
                infos[i]["terminal_observation"] = final[i]
                infos[i]["TimeLimit.truncated"] = bool(trunc[i])
            self.core.reset(torch.as_tensor(ids, device=self.core.device))
            obs = self._obs()
        else:
            obs = final
        return obs, reward.cpu().numpy().astype(np.float32), done, infos

    def seed(self, seed: int | None = None):
        self._seed = seed
        return [seed] * self.num_envs

    def close(self) -> None:
        return None

    def _indices(self, indices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        return [indices] if isinstance(indices, int) else list(indices)

    def get_attr(self, attr_name: str, indices=None) -> list:
        """The core's attribute (one core serves every swarm), once per index."""
        value = getattr(self, attr_name) if attr_name == "render_mode" else getattr(self.core, attr_name)
        return [value for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value, indices=None) -> None:
        raise AttributeError(f"SwarmSB3VecEnv: set {attr_name!r} on the EnvConfig before making the environment")

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list:
        raise AttributeError(f"SwarmSB3VecEnv has no per-swarm environments to call {method_name!r} on")

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._indices(indices)]
