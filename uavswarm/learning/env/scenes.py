"""uavswarm.learning.env.scenes: where the environment's scenes come from and how they are observed.

A scene source is the one place where the paper's environment and a world's differ; the core and
the tasks call it and never ask which one they have. :func:`scenes_class` picks it from the
configuration:

- :class:`PaperScenes` (``EnvConfig.world`` None): the paper's N = 4 UAVs drawn 20 m apart in
  the start cell (or fixed), one static jammer on its line (or fixed), every null at the jammer.
  Observation (``policy``): the UAVs' x (N) and y (N) over the corridor, their nulls' (cos, sin)
  (2N), the jammer relative to the swarm's centroid / 1000 m (2), the link capacities
  log10(1 + C) / 10 (N (N - 1)), then the task's part (the closed loop's epoch phase).
- :class:`WorldScenes` (a :class:`~uavswarm.problems.worlds.WorldConfig`): N UAVs, J jammers that
  move, 3-D. Observation: the UAVs' x, y [and z] (D N), their nulls' (cos, sin) at the strongest
  jammer (2N), per jammer either its position relative to the centroid / 1000 m and its velocity /
  50 m/s (2D; ``jammer_obs="position"``) or every UAV's noisy bearing to it as (cos, sin) (2N,
  UAV-major; ``"bearing"``), the link capacities (N (N - 1)), then the task's part.

In both, ``critic`` adds log10(1 + F) / 20 and each UAV's received jammer power / 100 dBm.
"""

from __future__ import annotations

import torch

from uavswarm.physics.geometry import GeometryConfig
from uavswarm.physics.radio import link_metrics, nulls_at_strongest, nulls_toward

__all__ = ["PaperScenes", "WorldScenes", "scenes_class", "swarm_parts", "groups"]


def swarm_parts(geometry: GeometryConfig, pos, nulls, shift=None) -> list:
    """The observation's first parts, in every layout: the UAVs' x, y (and z in 3-D) mapped to
    [-1, 1] over the corridor (x counted from the start cell, shifted by ``shift`` [B] m per
    epoch), then their nulls' cos and sin."""
    g = geometry
    span_x = g.target_cell.x_max - g.start_cell.x_min
    span_y = g.start_cell.y_max - g.start_cell.y_min
    x0 = g.start_cell.x_min if shift is None else (g.start_cell.x_min + shift).unsqueeze(-1)
    parts = [(pos[..., 0] - x0) / span_x * 2 - 1, (pos[..., 1] - g.start_cell.y_min) / span_y * 2 - 1]
    if pos.shape[-1] == 3:
        z0, z1 = g.altitude_m
        parts.append((pos[..., 2] - z0) / max(z1 - z0, 1e-9) * 2 - 1)
    rad = torch.deg2rad(nulls)
    return parts + [torch.cos(rad), torch.sin(rad)]


def groups(parts: list, m) -> dict[str, torch.Tensor]:
    """The ``policy`` group (the parts, flattened per environment) and the ``critic`` group
    (that, log10(1 + F) / 20 and each UAV's jammer power / 100 dBm)."""
    b = parts[0].shape[0]
    policy = torch.cat([p.reshape(b, -1) for p in parts], dim=-1)
    critic = torch.cat([policy, (torch.log10(1.0 + m.fitness) / 20.0).unsqueeze(-1), m.interference_dbm / 100.0], -1)
    return {"policy": policy, "critic": critic}


class PaperScenes:
    """The paper's scenes (see the module docstring). ``core``: the :class:`SwarmEnvCore` they fill."""

    world = None
    motion = None
    power_schedule = None
    #: a closed loop's epoch problem is well defined: the jammer stays where it is
    jammers_follow_episode = False

    # -- what the configuration asks of the scenes (no core yet) --------------------------------
    @staticmethod
    def n_uavs(cfg) -> int:
        return len(cfg.fixed_starts)

    @staticmethod
    def geometry(cfg) -> GeometryConfig:
        return cfg.geometry

    @staticmethod
    def config_dict(cfg, d: dict) -> dict:
        """The environment's settings as stored (and fingerprinted, e.g. the shipped policies' keys):
        the paper's environment leaves out the world's keys, as it always has."""
        for key in ("world", "jammer_obs", "bearing_noise_deg"):
            del d[key]
        return d

    def __init__(self, core):
        self.core = core
        self.n_jammers = 1
        self.fixed_starts = torch.tensor(core.cfg.fixed_starts, dtype=torch.float32, device=core.device)
        self.fixed_jammer = torch.tensor(core.cfg.fixed_jammer, dtype=torch.float32, device=core.device)

    def buffers(self, e: int, device) -> tuple[torch.Tensor, None]:
        """The jammers' state [E, 2] and the episode's path (none: the jammer stays)."""
        return torch.zeros(e, 2, device=device), None

    @staticmethod
    def power_buffers(e: int, device) -> tuple[None, None]:
        """The jammers' power state (none: the paper's jammer keeps its power)."""
        return None, None

    def power_next(self, pos, nulls, jammer):
        return None

    # -- drawing ---------------------------------------------------------------------------------
    def _sample_starts(self, k: int) -> torch.Tensor:
        core = self.core
        if not core.cfg.random_starts:
            return self.fixed_starts.expand(k, -1, -1).clone()
        return core.geometry.start_cell.sample_separated(
            k, core.n, core.cfg.start_min_separation, generator=core.generator, device=core.device
        )

    def _sample_jammer(self, k: int) -> torch.Tensor:
        core = self.core
        if not core.cfg.random_jammer:
            return self.fixed_jammer.expand(k, -1).clone()
        lo, hi = core.geometry.jammer_x_range_m
        x = lo + (hi - lo) * torch.rand(k, generator=core.generator, device=core.device)
        return torch.stack([x, torch.full_like(x, core.geometry.jammer_y_m)], -1)

    def draw(self, k: int, ids) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """k new scenes for the environments ``ids``: (starts, jammers, nulls)."""
        starts, jammer = self._sample_starts(k), self._sample_jammer(k)
        return starts, jammer, nulls_toward(starts, jammer)

    # -- the radio at a state ----------------------------------------------------------------------
    def nulls_at(self, pos, jammer, power=None) -> torch.Tensor:
        return nulls_toward(pos, jammer)

    def jammers_next(self, pos) -> torch.Tensor:
        """Where the jammers are one timeslot after now: where they are."""
        return self.core.jammer

    def step_metrics(self, pos, nulls, jammer, power=None):
        core = self.core
        return link_metrics(pos, nulls, jammer, core.radio, core.cfg.links, validate=False, keep_links=False)

    # -- observations ------------------------------------------------------------------------------
    def observation(self):
        core = self.core
        return self.observe(core.pos, core.nulls, core.jammer, core.t)

    def observe(self, pos, nulls, jammer, t):
        """Observations of arbitrary states: pos [B, N, 2], nulls [B, N], jammer [B, 2], t [B]
        (steps into the episode). Returns (groups, (fitness, c_avg, c_min) of the formation)."""
        core = self.core
        shift = torch.div(t, core.steps_per_epoch, rounding_mode="floor").to(pos.dtype) * core.geometry.corridor_shift_m
        m = link_metrics(pos, nulls, jammer, core.radio, core.cfg.links, validate=False)
        self.metrics = m
        parts = swarm_parts(core.geometry, pos, nulls, shift) + [
            (jammer - pos.mean(1)) / 1000.0,
            torch.log10(1.0 + m.capacity_links) / 10.0,
        ]
        parts += core.task.phase(core, t, pos.dtype)
        return groups(parts, m), (m.fitness, m.c_avg, m.c_min)

    def jammer_view(self) -> tuple[torch.Tensor, torch.Tensor]:
        """The jammers as the agents see them: positions [E, 1, 2] and velocities (0: it stays)."""
        jam = self.core.jammer.unsqueeze(1)
        return jam, torch.zeros_like(jam)

    def observe_scenes(self, starts, jammer, jammer_path=None, power_path=None) -> dict[str, torch.Tensor]:
        """The observation groups of M scenes at their first timeslot, as the environment observes
        them (a function of the state: the core may have any number of environments)."""
        t = torch.zeros(starts.shape[0], dtype=torch.long, device=starts.device)
        return self.observe(starts, nulls_toward(starts, jammer), jammer, t)[0]

    def obs_dim(self) -> int:
        n = self.core.n
        return 4 * n + 2 + n * (n - 1)

    # -- behaviour cloning's view ------------------------------------------------------------------
    def as_world(self):
        """The paper's scenes as a world (``WorldConfig.paper``): what a data set of drawn scenes of
        the paper's environment was drawn from."""
        from uavswarm.problems.worlds import WorldConfig

        return WorldConfig.paper(self.core.geometry)

    def observer(self, m: int):
        """The core that observes M scenes for cloning: this one (the observation is a function of
        the state)."""
        return self.core

    @staticmethod
    def scene_jammers(jammers: torch.Tensor) -> torch.Tensor:
        """Jammers [M, 1, 2] in this scene source's layout: [M, 2]."""
        return jammers[:, 0]


class WorldScenes:
    """A world's scenes (see the module docstring)."""

    #: in a closed loop the jammers move step by step along the episode's path
    jammers_follow_episode = True

    @staticmethod
    def n_uavs(cfg) -> int:
        return cfg.world.n_uavs

    @staticmethod
    def geometry(cfg) -> GeometryConfig:
        return cfg.world.geometry(cfg.geometry)

    @staticmethod
    def config_dict(cfg, d: dict) -> dict:
        d["world"] = cfg.world.to_dict()
        return d

    def __init__(self, core):
        self.core = core
        self.world = core.cfg.world
        self.motion = self.world.jammer_motion()
        self.n_jammers = self.world.n_jammers
        #: the jammers' power schedule (None: constant, the paper's)
        self.power_schedule = self.world.jammer_power()

    def buffers(self, e: int, device) -> tuple[torch.Tensor, torch.Tensor | None]:
        """The jammers' state [E, J, D] and, where the task keeps one, their paths [E, T, J, D]
        (epoch task: a random motion's path over the epoch; closed loop: every motion's path over
        the episode's timeslots but a reactive one's, made step by step toward the swarm it sees)."""
        core, task = self.core, self.core.task
        jammer = torch.zeros(e, self.n_jammers, core.dims, device=device)
        keep = task.keeps_path(self.motion)
        path = torch.zeros(e, task.path_slots(core), self.n_jammers, core.dims, device=device) if keep else None
        return jammer, path

    def power_buffers(self, e: int, device) -> tuple[torch.Tensor | None, torch.Tensor | None]:
        """The jammers' power offsets now [E, J] and, for a schedule that does not react, over the
        episode's (epoch task: the epoch's) timeslots [E, T, J]; (None, None) without a schedule."""
        if self.power_schedule is None:
            return None, None
        power = torch.zeros(e, self.n_jammers, device=device)
        slots = self.core.task.path_slots(self.core)
        path = None if self.power_schedule.reactive else torch.zeros(e, slots, self.n_jammers, device=device)
        return power, path

    def scheduled_powers(self, k: int) -> torch.Tensor:
        """k scenes' offsets [k, T, J] of a schedule that does not react (drawn with the core's
        generator when it is random)."""
        core, p = self.core, self.power_schedule
        slots = core.power_path.shape[1]
        gen = core.generator if p.random else None
        return p.offsets(k, self.n_jammers, slots, core.geometry.timeslot_s, generator=gen, device=core.device)

    def draw(self, k: int, ids) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        core = self.core
        starts, jammer, path = self.world.draw(
            k, core.geometry, core.cfg.start_min_separation, generator=core.generator, device=core.device
        )
        if core.task.episode_path and core.jammer_path is not None:  # the whole episode's path
            path = self.motion.path(
                jammer,
                core.jammer_path.shape[1],
                core.geometry.timeslot_s,
                generator=core.generator if self.motion.random else None,
            )
        if path is not None:
            core.jammer_path[ids] = path
        power = None
        if self.power_schedule is not None:
            power = torch.zeros(k, self.n_jammers, device=core.device)
            if core.power_path is not None:
                powers = self.scheduled_powers(k)
                core.power_path[ids] = powers
                power = powers[:, 0]
            core.power[ids] = power
        return starts, jammer, nulls_at_strongest(starts, jammer, core.radio, jammer_power_db=power)

    def nulls_at(self, pos, jammer, power=None) -> torch.Tensor:
        return nulls_at_strongest(pos, jammer, self.core.radio, jammer_power_db=power)

    def power_next(self, pos, nulls, jammer) -> torch.Tensor | None:
        """The jammers' offsets [E, J] one timeslot after now: on the episode's path, or (reactive)
        the schedule's reaction to the swarm's C_min now (the state ``pos``, ``nulls``, ``jammer``)."""
        core = self.core
        if core.power is None:
            return None
        if core.power_path is not None:
            return core.power_path[
                torch.arange(core.num_envs, device=core.device), (core.t + 1).clamp_max(core.power_path.shape[1] - 1)
            ]
        m = self.step_metrics(pos, nulls, jammer, core.power)
        return self.power_schedule.react(core.power, m.c_min)

    def jammers_next(self, pos: torch.Tensor) -> torch.Tensor:
        """Where the jammers are one timeslot after now [E, J, D]: on their episode's path, or
        (reactive) a step toward the swarm's centroid ``pos`` [E, N, D] now (as in the epoch's
        scorer: during timeslot t, toward the centroid at t)."""
        core = self.core
        if core.jammer_path is not None:  # (past the horizon, the path's last point)
            return core.jammer_path[
                torch.arange(core.num_envs, device=core.device), (core.t + 1).clamp_max(core.jammer_path.shape[1] - 1)
            ]
        hover = pos.unsqueeze(1).unsqueeze(1).expand(-1, 1, 2, -1, -1)  # [E, 1, 2, N, D]
        return self.motion.path(core.jammer, 2, core.geometry.timeslot_s, swarm=hover)[:, 0, 1]

    def step_metrics(self, pos, nulls, jammer, power=None):
        core = self.core
        return link_metrics(
            pos,
            nulls if core.cfg.control_nulls else "strongest",
            jammer,
            core.radio,
            core.cfg.links,
            multi_jammer=True,
            validate=False,
            keep_links=False,
            jammer_power_db=power,
        )

    def observation(self):
        """The observation groups of the environments' state (the layout of the module docstring)
        and the metrics of the current formation."""
        core = self.core
        b = core.num_envs
        pos, jam = core.pos, core.jammer
        parts = swarm_parts(core.geometry, pos, core.nulls, core.task.corridor_shift(core))
        if core.cfg.jammer_obs == "position":
            vel = core.task.jammer_velocity(core)
            rel = (jam - pos.mean(1, keepdim=True)) / 1000.0
            parts.append(torch.cat([rel, vel / 50.0], -1).reshape(b, -1))  # per jammer: relative position, velocity
        else:
            delta = jam.unsqueeze(1) - pos.unsqueeze(2)  # [E, N, J, D]: UAV -> jammer
            bearing = torch.atan2(delta[..., 1], delta[..., 0])
            noise = torch.randn(bearing.shape, generator=core.generator, device=core.device)
            bearing = bearing + torch.deg2rad(torch.tensor(core.cfg.bearing_noise_deg, device=core.device)) * noise
            parts.append(torch.stack([torch.cos(bearing), torch.sin(bearing)], -1).transpose(1, 2).reshape(b, -1))
        nulls = core.nulls if core.cfg.control_nulls else "strongest"
        m = link_metrics(
            pos, nulls, jam, core.radio, core.cfg.links, multi_jammer=True, validate=False, jammer_power_db=core.power
        )
        self.metrics = m
        parts.append(torch.log10(1.0 + m.capacity_links) / 10.0)
        if self.power_schedule is not None:  # a power schedule is seen as it is received, never as scheduled
            parts.append(m.interference_dbm / 100.0)
        parts += core.task.phase(core, core.t, pos.dtype)
        return groups(parts, m), (m.fitness, m.c_avg, m.c_min)

    def jammer_view(self) -> tuple[torch.Tensor, torch.Tensor]:
        """The jammers as the agents see them: positions [E, J, D] and velocities over the next timeslot."""
        return self.core.jammer, self.core.task.jammer_velocity(self.core)

    def observe_scenes(self, starts, jammer, jammer_path=None, power_path=None) -> dict[str, torch.Tensor]:
        """The observation groups of M scenes at their first timeslot: a world's core of exactly M
        environments takes them as its state (:meth:`SwarmEnvCore.set_scenes`) and observes it."""
        self.core.set_scenes(starts, jammer, jammer_path, power_path=power_path)
        return self.core.observations()

    def as_world(self):
        return self.world

    def observer(self, m: int):
        """The core that observes M scenes for cloning: a scratch core of exactly M environments on
        the CPU, whose state the scenes become."""
        import dataclasses

        return type(self.core)(dataclasses.replace(self.core.cfg, num_envs=m, device="cpu"))

    @staticmethod
    def scene_jammers(jammers: torch.Tensor) -> torch.Tensor:
        """Jammers [M, J, D], as they are."""
        return jammers

    def obs_dim(self) -> int:
        core = self.core
        n, j, d = core.n, self.n_jammers, core.dims
        per_jammer = 2 * d if core.cfg.jammer_obs == "position" else 2 * n
        return d * n + 2 * n + j * per_jammer + n * (n - 1) + (n if self.power_schedule is not None else 0)


def scenes_class(cfg) -> type[PaperScenes] | type[WorldScenes]:
    """The scene source of an environment configuration: the paper's, or its world's."""
    return PaperScenes if cfg.world is None else WorldScenes
