"""uavswarm.learning.env.core: the batched environment, E swarms stepped at once in torch.

:class:`SwarmEnvCore` holds the state of every environment (the epoch's starts, the positions,
nulls and jammers, the step within the episode) on CPU or CUDA, with no Python loop over
environments. What an episode asks is its task's (:mod:`uavswarm.learning.env.tasks`); where the
scenes come from and how they are observed is its scene source's
(:mod:`uavswarm.learning.env.scenes`). It scores through the same kernel, scorer and collision
rules as the planners.
"""

from __future__ import annotations

import torch

from uavswarm import threads
from uavswarm.learning.env.agents import AgentTask
from uavswarm.learning.env.config import EnvConfig
from uavswarm.learning.env.scenes import scenes_class
from uavswarm.learning.env.tasks import ClosedLoopTask, EpochTask
from uavswarm.problems.epoch import EpochProblem

__all__ = ["SwarmEnvCore", "TASKS"]

#: mode name -> task (``EnvConfig.mode``); unknown names are refused by the configuration
TASKS: dict[str, type] = {task.name: task for task in (EpochTask, ClosedLoopTask, AgentTask)}


class SwarmEnvCore:
    """The batched environment: E swarms, torch tensors in and out (no front-end conventions).

    State: ``starts`` [E, N, D] (the current epoch's), ``pos`` [E, N, D], ``nulls`` [E, N]
    (degrees), ``jammer`` ([E, 2] in the paper's scenes, [E, J, D] in a world's), ``t`` [E]
    (steps into the episode), and where kept ``jammer_path`` [E, T, J, D]; in a world with a power
    schedule, ``power`` [E, J] (the jammers' offsets now, dB) and, for a schedule that does not react,
    ``power_path`` [E, T, J]."""

    def __init__(self, cfg: EnvConfig):
        threads.ensure()
        self.cfg = cfg
        self.task = TASKS[cfg.mode]
        self.geometry = cfg.world_geometry()
        self.radio = cfg.radio
        self.device = torch.device(cfg.device)
        self.num_envs, self.n = cfg.num_envs, cfg.n_uavs
        self.dims = self.geometry.dims
        self.steps_per_epoch = self.geometry.timeslots - 1
        self.max_episode_length = self.task.episode_length(self)
        #: the closed loop's flat action size (D N, and N nulls); ``action_shape``: the task's
        self.num_actions = self.dims * self.n + (self.n if cfg.control_nulls else 0)
        self.action_shape = self.task.action_shape(self)
        self.generator = torch.Generator(device=self.device).manual_seed(cfg.seed)
        e, n, dev = self.num_envs, self.n, self.device
        self.starts = torch.zeros(e, n, self.dims, device=dev)  # start of the current epoch
        self.pos = torch.zeros(e, n, self.dims, device=dev)  # current positions
        self.nulls = torch.zeros(e, n, device=dev)
        self.scenes = scenes_class(cfg)(self)
        #: the world (None: the paper's scenes) and its jammers' motion (None: the jammer stays)
        self.world, self.motion = self.scenes.world, self.scenes.motion
        self.jammer, self.jammer_path = self.scenes.buffers(e, dev)
        self.power, self.power_path = self.scenes.power_buffers(e, dev)
        self.t = torch.zeros(e, dtype=torch.long, device=dev)  # step within the episode
        self.epoch_reward = torch.zeros(e, device=dev)  # the closed loop: the current epoch's rewards so far
        #: reward="epoch": the current epoch's F_t summed over its timeslots so far, its start's
        #: included (NaN: not yet known, at an episode's start)
        self.epoch_fsum = torch.full((e,), float("nan"), device=dev)
        #: (fitness, c_avg, c_min) of the observed formation, kept by an epoch task for its step
        self.first_metrics = None
        self.reset(torch.arange(e, device=dev))

    def seed(self, seed: int) -> None:
        self.generator.manual_seed(seed)

    def reset(self, env_ids: torch.Tensor | None = None) -> None:
        """Reset the given environments (distinct ids; all when None)."""
        if env_ids is None:
            env_ids = torch.arange(self.num_envs, device=self.device)
        if env_ids.numel() == 0:
            return
        k = env_ids.numel()
        ids = slice(None) if k == self.num_envs else env_ids  # every env (each episode is one step): no scatter
        starts, jammer, nulls = self.scenes.draw(k, ids)
        self.starts[ids] = starts
        self.pos[ids] = starts
        self.jammer[ids] = jammer
        self.t[ids] = 0
        self.epoch_reward[ids] = 0.0
        self.epoch_fsum[ids] = float("nan")
        self.nulls[ids] = nulls
        self.first_metrics = None  # metrics of the current formation, cached by observations()

    _STATE = ("starts", "pos", "nulls", "jammer", "t")

    def _state_keys(self) -> tuple[str, ...]:
        extra = tuple(k for k in ("jammer_path", "power", "power_path") if getattr(self, k) is not None)
        return self._STATE + extra

    def state(self, env_ids: torch.Tensor) -> dict[str, torch.Tensor]:
        """A copy of the given environments' state (see :meth:`set_state`)."""
        return {k: getattr(self, k)[env_ids].clone() for k in self._state_keys() + ("epoch_reward", "epoch_fsum")}

    def set_state(self, env_ids: torch.Tensor, state: dict[str, torch.Tensor]) -> None:
        """Set the given environments' state (the keys of :meth:`state`; ``epoch_reward``, the
        closed loop's rewards so far in the current epoch, is 0 when left out: a state at an
        epoch's start, and ``epoch_fsum`` is then recomputed at the next step)."""
        for k in self._state_keys():
            getattr(self, k)[env_ids] = state[k]
        self.epoch_reward[env_ids] = state["epoch_reward"] if "epoch_reward" in state else 0.0
        self.epoch_fsum[env_ids] = state["epoch_fsum"] if "epoch_fsum" in state else float("nan")

    def set_scenes(self, starts, jammer, jammer_path=None, *, pos=None, t=None, power_path=None) -> None:
        """Put M scenes into a core of exactly M environments: the epoch's starts [M, N, D], the
        UAVs at ``pos`` (default: the starts) ``t`` steps into the episode (default 0), the jammers
        with the episode's path [M, T, J, D] where the core keeps one, each null as the scenes
        point it. Raises ``ValueError`` when M is not the number of environments."""
        m = starts.shape[0]
        if self.num_envs != m:
            raise ValueError(f"setting {m} scenes of a world needs a core of {m} environments, got {self.num_envs}")
        pos = starts if pos is None else pos
        t = torch.zeros(m, dtype=torch.long, device=starts.device) if t is None else t
        if self.power is not None:  # the power at t: on the path, or a reactive schedule's start (0 dB)
            if self.power_path is not None:
                if power_path is None:
                    power_path = self.scenes.scheduled_powers(m)
                power = power_path[torch.arange(m, device=starts.device), t.clamp_max(power_path.shape[1] - 1)]
            else:
                power = torch.zeros(m, self.scenes.n_jammers, device=starts.device)
        state = {
            "starts": starts,
            "pos": pos,
            "jammer": jammer,
            "t": t,
            "nulls": self.scenes.nulls_at(pos, jammer, None if self.power is None else power),
        }
        if self.jammer_path is not None:
            state["jammer_path"] = jammer_path
        if self.power is not None:
            state["power"] = power
            if self.power_path is not None:
                state["power_path"] = power_path
        self.set_state(torch.arange(m, device=self.device), state)

    def problem(self, env_ids=None) -> EpochProblem:
        """The epoch problems the environments face now (their starts, jammers and the world's motion)."""
        if self.task.episode_path and self.scenes.jammers_follow_episode:
            raise ValueError(
                "problem(): a world's epoch problem is epoch mode's; in timeslot mode the jammers move "
                "step by step over the episode (SwarmEnvCore.jammer, jammer_path)"
            )
        sl = slice(None) if env_ids is None else env_ids
        return EpochProblem(
            self.starts[sl],
            self.jammer[sl],
            self.cfg.rule,
            self.radio,
            self.geometry,
            continuous_rule3=self.cfg.continuous_rule3,
            links=self.cfg.links,
            jammer_motion=self.motion,
            jammer_path=None if self.jammer_path is None else self.jammer_path[sl],
            jammer_power=self.scenes.power_schedule,
            power_path=None if self.power_path is None else self.power_path[sl],
        )

    def corridor_shift(self) -> torch.Tensor:
        """How far the corridor has moved [E] (m): one cell per finished epoch."""
        epoch = torch.div(self.t, self.steps_per_epoch, rounding_mode="floor")
        return epoch.to(torch.float32) * self.geometry.corridor_shift_m

    # -- observations ----------------------------------------------------------------------------
    def observations(self) -> dict[str, torch.Tensor]:
        """The observation groups of every environment: ``policy`` and ``critic`` [E, obs] (the
        per-agent task: ``policy`` and ``state`` [E, N, obs])."""
        obs, first = self.task.observe(self)
        if self.task.caches_first:  # timeslot 0 of the epoch the step will score
            self.first_metrics = first
        return obs

    def observe(self, pos, nulls, jammer, t):
        """The paper's scenes: observations of arbitrary states (see ``PaperScenes.observe``)."""
        return self.scenes.observe(pos, nulls, jammer, t)

    def observe_scenes(self, starts, jammer, jammer_path=None, power_path=None) -> dict[str, torch.Tensor]:
        """The observation groups of M scenes at their first timeslot, as the environment observes
        them: starts [M, N, D], the jammers ([M, 2] in the paper's scenes, [M, J, D] and a random
        motion's paths [M, T, J, D] in a world's, whose core must have exactly M environments)."""
        return self.scenes.observe_scenes(starts, jammer, jammer_path, power_path)

    @property
    def obs_dims(self) -> dict[str, int]:
        return self.task.obs_dims(self)

    # -- stepping --------------------------------------------------------------------------------
    def _action_bounds(self, dtype=torch.float32, device=None):
        lo, hi = self.geometry.bounds(self.geometry.target_cell)  # the target cell (and the altitude band)
        return (
            torch.tensor(lo, dtype=dtype, device=device or self.device),
            torch.tensor(hi, dtype=dtype, device=device or self.device),
        )

    def finals_from_action(self, actions: torch.Tensor) -> torch.Tensor:
        """Epoch task: actions [E, D N] in [-1, 1] -> finals [E, N, D] in the target cell (D = 2, or 3 in 3-D)."""
        lo, hi = self._action_bounds()
        d = self.dims
        a = actions[:, : d * self.n].clamp(-1.0, 1.0).view(-1, self.n, d)
        return lo + (a + 1.0) * 0.5 * (hi - lo)

    def action_from_finals(self, finals: torch.Tensor) -> torch.Tensor:
        """The inverse of :meth:`finals_from_action` (for behaviour cloning): [..., N, D] -> [..., D N]."""
        lo, hi = self._action_bounds(finals.dtype, finals.device)
        return ((finals - lo) / (hi - lo) * 2.0 - 1.0).flatten(-2)

    def step(self, actions: torch.Tensor):
        """Apply actions [E, *action_shape] ([E, num_actions]; the per-agent task's [E, N, act]): the
        task's step. Returns (reward [E], terminated [E],
        truncated [E], info) where info holds per-env fitness, c_avg, c_min, violation (this step).
        Finished environments are *not* reset here; front ends decide when (see :meth:`reset`).
        A wrong shape or a NaN raises ``ValueError``."""
        want = (self.num_envs, *self.action_shape)
        if tuple(actions.shape) != want:
            raise ValueError(f"actions must have shape {want}, got {tuple(actions.shape)}")
        actions = actions.to(self.device, torch.float32)
        if not bool(torch.isfinite(actions).all()):
            raise ValueError("actions contain NaN or infinite values")
        return self.task.step(self, actions)
