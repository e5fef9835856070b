"""uavswarm.learning.env.frontends: the environment as rsl-rl and gymnasium see it.

:class:`RslRlVecEnv` (rsl-rl's ``VecEnv``: TensorDict observations, resets in the constructor,
auto-resets inside ``step``), :class:`SwarmVectorEnv` (a gymnasium 1.x ``VectorEnv``, numpy in and
out, registered as ``UAVSwarm-v0``: ``gymnasium.make_vec("UAVSwarm-v0", num_envs=N)`` after
``import uavswarm``) and :class:`SwarmGymEnv` (one environment, ``gymnasium.make("UAVSwarm-v0")``,
which passes gymnasium's ``check_env``).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch
from gymnasium.vector import AutoresetMode, VectorEnv
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from uavswarm import threads
from uavswarm.learning.env.config import EnvConfig
from uavswarm.learning.env.core import TASKS, SwarmEnvCore
from uavswarm.physics.geometry import GeometryConfig

__all__ = ["RslRlVecEnv", "RslRlAgentsVecEnv", "SwarmVectorEnv", "SwarmGymEnv", "make_gym_vector_env"]


class RslRlVecEnv(VecEnv):
    """rsl-rl ``VecEnv`` over the core: resets in the constructor, auto-resets inside ``step``
    (the returned observations are post-reset), ``extras["time_outs"]`` and ``extras["log"]``."""

    def __init__(self, cfg: EnvConfig):
        if cfg.mode == "agents":
            raise ValueError("RslRlVecEnv steps the centralised tasks; the per-agent task's is RslRlAgentsVecEnv")
        self.core = SwarmEnvCore(cfg)
        self.cfg = cfg
        self.num_envs = cfg.num_envs
        self.num_actions = self.core.num_actions
        self.max_episode_length = self.core.max_episode_length
        self.device = self.core.device
        self.episode_length_buf = torch.zeros(self.num_envs, dtype=torch.long, device=self.device)
        #: per step: (mean reward, mean log10(1 + F), violation rate), for reward curves
        self.history: list[tuple[float, float, float]] = []

    def get_observations(self) -> TensorDict:
        return TensorDict(self.core.observations(), batch_size=[self.num_envs], device=self.device)

    def step(self, actions: torch.Tensor):
        threads.rebalance()
        reward, terminated, truncated, info = self.core.step(actions)
        done = terminated | truncated
        self.episode_length_buf += 1
        ids = done.nonzero().squeeze(-1)
        self.core.reset(ids)
        self.episode_length_buf[ids] = 0
        self.history.append(
            (
                float(reward.mean()),
                float(torch.log10(1.0 + info["fitness"]).mean()),
                float(info["violation"].float().mean()),
            )
        )
        extras = {
            "time_outs": truncated,
            "log": {
                "Episode/fitness": info["fitness"].mean(),
                "Episode/log10_fitness": torch.log10(1.0 + info["fitness"]).mean(),
                "Episode/c_avg": info["c_avg"].mean(),
                "Episode/c_min": info["c_min"].mean(),
                "Episode/collision_rate": info["violation"].float().mean(),
            },
        }
        return self.get_observations(), reward, done, extras


class RslRlAgentsVecEnv(RslRlVecEnv):
    """rsl-rl ``VecEnv`` over the per-agent task (``EnvConfig.mode="agents"``) with the agents as rows:
    ``num_envs`` = E N rows (environment-major: row e N + i is agent i of environment e), each with
    its own ``policy`` observation and the global ``state``, its own action, and the team's reward,
    done and time-out repeated per agent. One actor over the rows is parameter sharing; its critic
    reads ``policy`` and ``state`` (MAPPO) or ``policy`` alone (IPPO), as the runner's ``obs_groups``
    say."""

    def __init__(self, cfg: EnvConfig):
        if cfg.mode != "agents":
            raise ValueError(f"RslRlAgentsVecEnv steps the per-agent task: EnvConfig(mode='agents'), got {cfg.mode!r}")
        self.core = SwarmEnvCore(cfg)
        self.cfg = cfg
        self.n_agents = self.core.n
        self.num_envs = cfg.num_envs * self.n_agents
        self.num_actions = self.core.action_shape[-1]
        self.max_episode_length = self.core.max_episode_length
        self.device = self.core.device
        self.episode_length_buf = torch.zeros(self.num_envs, dtype=torch.long, device=self.device)
        self.history: list[tuple[float, float, float]] = []

    def get_observations(self) -> TensorDict:
        obs = self.core.observations()
        return TensorDict({k: v.reshape(self.num_envs, -1) for k, v in obs.items()}, batch_size=[self.num_envs])

    def step(self, actions: torch.Tensor):
        threads.rebalance()
        e, n = self.cfg.num_envs, self.n_agents
        reward, terminated, truncated, info = self.core.step(actions.reshape(e, n, -1))
        done = terminated | truncated
        self.episode_length_buf += 1
        self.core.reset(done.nonzero().squeeze(-1))
        rows = done.repeat_interleave(n)
        self.episode_length_buf[rows] = 0
        fit = torch.log10(1.0 + info["fitness"])
        self.history.append((float(reward.mean()), float(fit.mean()), float(info["violation"].float().mean())))
        extras = {
            "time_outs": truncated.repeat_interleave(n),
            "log": {
                "Episode/fitness": info["fitness"].mean(),
                "Episode/log10_fitness": fit.mean(),
                "Episode/c_avg": info["c_avg"].mean(),
                "Episode/c_min": info["c_min"].mean(),
                "Episode/collision_rate": info["violation"].float().mean(),
            },
        }
        return self.get_observations(), reward.repeat_interleave(n), rows, extras


# ----------------------------------------------------------------------------------------------
# gymnasium front end


class SwarmVectorEnv(VectorEnv):
    """gymnasium 1.x ``VectorEnv`` over the core; numpy observations, actions and rewards.

    ``autoreset_mode``: ``"next_step"`` (gymnasium's default: the step after an episode ends
    resets that sub-environment and returns its first observation with reward 0) or
    ``"same_step"`` (the ending step already returns the reset observation; the last one
    is in ``infos["final_obs"]``). Observations are the ``policy`` group. For torch
    tensors without copies use :class:`SwarmEnvCore` (``env.core``) directly.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 16, autoreset_mode: str | AutoresetMode = "next_step", **cfg_kwargs):
        mode = (
            AutoresetMode(autoreset_mode)
            if isinstance(autoreset_mode, AutoresetMode)
            else {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP}.get(autoreset_mode)
        )
        if mode is None:
            raise ValueError(f"autoreset_mode must be 'next_step' or 'same_step', got {autoreset_mode!r}")
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        _episode_steps(cfg_kwargs)
        self.core = SwarmEnvCore(EnvConfig(num_envs=num_envs, **cfg_kwargs))
        self.num_envs = num_envs
        dims = self.core.obs_dims["policy"]
        self.single_observation_space = gym.spaces.Box(-np.inf, np.inf, (dims,), np.float32)
        self.single_action_space = gym.spaces.Box(-1.0, 1.0, (self.core.num_actions,), np.float32)
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, num_envs)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, num_envs)
        self._needs_reset = np.zeros(num_envs, dtype=bool)
        self._ep_t = np.zeros(num_envs, dtype=np.int64)

    def _obs(self) -> np.ndarray:
        return self.core.observations()["policy"].cpu().numpy().astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self.core.seed(int(seed))
        self.core.reset()
        self._needs_reset[:] = False
        self._ep_t[:] = 0
        return self._obs(), {}

    def step(self, actions):
        a = torch.as_tensor(np.asarray(actions, dtype=np.float32), device=self.core.device)
        if a.shape != (self.num_envs, self.core.num_actions):
            raise ValueError(f"actions must have shape {(self.num_envs, self.core.num_actions)}, got {tuple(a.shape)}")
        pending = torch.as_tensor(self._needs_reset, device=self.core.device).nonzero().squeeze(-1)
        if pending.numel():  # next-step autoreset: these start a new episode and ignore the action
            self.core.reset(pending)
            fresh = self.core.state(pending)
        reward, term, trunc, info = self.core.step(a)
        reward, term, trunc = reward.cpu().numpy().astype(np.float64), term.cpu().numpy(), trunc.cpu().numpy()
        infos: dict = {"fitness": info["fitness"].cpu().numpy(), "violation": info["violation"].cpu().numpy()}
        if self.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP:
            if pending.numel():  # back to their first state: reward 0, not done
                self.core.set_state(pending, fresh)
                p = pending.cpu().numpy()
                reward[p], term[p], trunc[p] = 0.0, False, False
            obs = self._obs()
            self._needs_reset = term | trunc
        else:
            done = term | trunc
            final = self._obs()
            self.core.reset(torch.as_tensor(done, device=self.core.device).nonzero().squeeze(-1))
            obs = self._obs()
            if done.any():
                infos["final_obs"] = np.where(done[:, None], final, np.nan).astype(np.float32)
                infos["_final_obs"] = done.copy()
        return obs, reward, term, trunc, infos


def _episode_steps(cfg_kwargs: dict) -> None:
    """gymnasium's ``max_episode_steps`` in terms of the task's own horizon (in place; see the
    tasks' ``episode_steps``): anything the task cannot take raises, naming the value."""
    steps = cfg_kwargs.pop("max_episode_steps", None)
    if steps is None:
        return
    mode = cfg_kwargs.get("mode", "epoch")
    if mode not in TASKS:
        raise ValueError(f"unknown env mode {mode!r}; expected one of {list(TASKS)}")
    per_epoch = GeometryConfig.from_dict(cfg_kwargs.get("geometry", GeometryConfig())).timeslots - 1
    TASKS[mode].episode_steps(steps, per_epoch, cfg_kwargs)


class SwarmGymEnv(gym.Env):
    """One swarm as a plain gymnasium ``Env`` (``gymnasium.make("UAVSwarm-v0")``): the same core
    with a single environment, numpy in and out, no auto-reset (call ``reset`` after an episode
    ends). Takes :class:`EnvConfig`'s keywords; ``num_envs`` is 1."""

    metadata = {"render_modes": []}

    def __init__(self, **cfg_kwargs):
        if cfg_kwargs.pop("num_envs", 1) != 1:
            raise ValueError("SwarmGymEnv is a single environment; use gymnasium.make_vec for a batch")
        _episode_steps(cfg_kwargs)
        self.core = SwarmEnvCore(EnvConfig(num_envs=1, **cfg_kwargs))
        dims = self.core.obs_dims["policy"]
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (dims,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (self.core.num_actions,), np.float32)
        self._done = True

    def _obs(self) -> np.ndarray:
        return self.core.observations()["policy"][0].cpu().numpy().astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self.core.seed(int(seed))
        self.core.reset()
        self._done = False
        return self._obs(), {}

    def step(self, action):
        if self._done:
            raise RuntimeError("the episode is over: call reset() first")
        a = torch.as_tensor(np.asarray(action, dtype=np.float32), device=self.core.device).reshape(1, -1)
        if a.shape[1] != self.core.num_actions:
            raise ValueError(f"action must have shape ({self.core.num_actions},), got {np.shape(action)}")
        reward, term, trunc, info = self.core.step(a)
        term, trunc = bool(term[0]), bool(trunc[0])
        self._done = term or trunc
        infos = {"fitness": float(info["fitness"][0]), "violation": bool(info["violation"][0])}
        return self._obs(), float(reward[0]), term, trunc, infos


def make_gym_vector_env(num_envs: int = 16, **kwargs):
    """The gymnasium vector entry point (``vector_entry_point`` of ``UAVSwarm-v0``)."""
    return SwarmVectorEnv(num_envs=num_envs, **kwargs)
