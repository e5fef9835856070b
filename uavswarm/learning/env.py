"""uavswarm.learning.env: a tensorized environment of E swarms, with rsl-rl and gymnasium front ends.

One torch core (:class:`SwarmEnvCore`) steps all E environments at once on CPU or CUDA; no
Python loop over environments. It scores through the same kernel and collision rules as the GA
(:func:`uavswarm.problems.epoch.score_finals`, :func:`uavswarm.physics.radio.link_metrics`).

Modes (``EnvConfig.mode``):

- ``epoch`` (as released): one decision per episode. Action: the N final positions in the
  target cell, normalised to [-1, 1]; the plan is the linear blend over the 6 timeslots with
  the nulls at the jammer; reward log10(1 + F) of the epoch, 0 on a violation of the rule.
  With ``safety_layer=True`` (rules 2-3) the planned finals pass through
  :func:`uavswarm.physics.geometry.repair_finals` first, so no executed plan violates the rule (the
  starts are drawn 20 m apart, which makes the repair always succeed).
- ``timeslot`` (closed loop): one step per timeslot. Action: a displacement per UAV in
  [-1, 1]^2 times the speed limit's step (44.6 m; the vector is clipped to that length),
  optionally the null directions too (``control_nulls``); reward log10(1 + F_t) at the new
  positions; on a violation minus the epoch's rewards so far, so a failed epoch returns 0 (as a
  failed plan's reward in epoch mode). Episodes last ``epochs_per_episode`` epochs (5 steps each);
  the corridor shifts by one cell per epoch, and at each epoch's end every UAV must be in the
  target cell (otherwise: the epoch returns 0, episode over), as must the rule-2 separation. A rule-3
  violation (continuous check over the step) ends the episode too. The end of the horizon is
  reported as a time-out (the mission would go on).

Observation (``policy`` group, float32, in [-1, 1] or close): UAV positions in the current
corridor frame, null directions as (cos, sin), the jammer relative to the swarm's centroid
(/ 1000 m), the per-link capacities log10(1 + C) / 10 of the current formation (12 links for
N = 4), and in timeslot mode the phase of the epoch. The ``critic`` group adds privileged
information: log10(1 + F) of the current formation / 20 and each UAV's received jammer power
(dBm / 100).

**Worlds** (``EnvConfig.world``, a :class:`uavswarm.problems.worlds.WorldConfig`; both modes): N UAVs,
J jammers that move, 3-D. Each reset draws a scene of the world (starts 20 m apart, jammers from
their regions, a random motion's paths); in epoch mode the action is the N finals [-1, 1]^D (D = 3
in 3-D, the last coordinate the altitude band) and the reward scores the plan against the jammers
where they are at each timeslot; ``safety_layer`` works in every world (in 3-D too) as in the
paper's. In timeslot mode the action is a displacement per UAV in [-1, 1]^D times the speed
limit's step (the vector clipped to 44.6 m, positions clipped to the corridor and the altitude
band), the jammers move one timeslot per step along the episode's path (drawn at reset over all
its timeslots, so a patrol goes on across epochs) or, reactive, 44.6 m toward the swarm's centroid
before the step; the nulls point at each UAV's strongest jammer at the new positions
(``control_nulls``: the actions' azimuths, in the plane); rules, rewards and the episode's end as
in the paper's closed loop. Observation layout (``policy``), in this order: the UAVs' x (N), y
(N) [and z (N) in 3-D, the band mapped to [-1, 1]]; their nulls' (cos, sin) (2N, azimuth, at the
strongest jammer); then per jammer k = 1..J, with ``jammer_obs="position"``: its position
relative to the swarm's centroid / 1000 m (D) and its velocity over the first timeslot / 50 m/s
(D; a reactive jammer's as if the swarm hovered); with ``jammer_obs="bearing"`` (an unknown
jammer position): for every UAV the bearing to jammer k as (cos, sin) with Gaussian noise of
``bearing_noise_deg`` drawn at each observation (2N per jammer, UAV-major); then the per-link
capacities log10(1 + C) / 10 (N (N - 1)); in timeslot mode the positions are over the current
epoch's corridor, the jammer's velocity is over the next timeslot and the phase of the epoch
comes last (1). ``critic`` as above.

Front ends: :class:`RslRlVecEnv` (rsl-rl's ``VecEnv``: TensorDict observations, resets in the
constructor, auto-resets inside ``step``) and :class:`SwarmVectorEnv` (a gymnasium 1.x
``VectorEnv``, numpy in and out, registered as ``UAVSwarm-v0``: ``gymnasium.make_vec(
"UAVSwarm-v0", num_envs=N)`` after ``import uavswarm``) and :class:`SwarmGymEnv` (one
environment, ``gymnasium.make("UAVSwarm-v0")``, which passes gymnasium's ``check_env``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch
from gymnasium.vector import AutoresetMode, VectorEnv
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from uavswarm import threads
from uavswarm._checks import check_device
from uavswarm.physics.geometry import GeometryConfig, check_collisions, check_rule
from uavswarm.physics.radio import LINK_MODES, RadioConfig, link_metrics, nulls_at_strongest, nulls_toward
from uavswarm.problems.epoch import EpochProblem, jammer_velocity, repair_plan, score_finals

__all__ = ["EnvConfig", "SwarmEnvCore", "RslRlVecEnv", "SwarmVectorEnv", "SwarmGymEnv", "MODES"]

MODES = ("epoch", "timeslot")
JAMMER_OBS = ("position", "bearing")
DEFAULT_FIXED_STARTS = ((10.0, 10.0), (10.0, 50.0), (50.0, 10.0), (50.0, 50.0))


@dataclass
class EnvConfig:
    """Environment settings (a dataclass: rsl-rl's writers call ``asdict`` on ``env.cfg``)."""

    num_envs: int = 4096
    mode: str = "epoch"
    rule: int = 2
    #: the radio model: a RadioConfig, or a preset name as shorthand (resolved here)
    radio: RadioConfig | str = "standard"
    geometry: GeometryConfig = dataclasses.field(default_factory=GeometryConfig)
    links: str = "routed"
    continuous_rule3: bool = True
    random_starts: bool = True
    random_jammer: bool = True
    fixed_starts: tuple = DEFAULT_FIXED_STARTS
    fixed_jammer: tuple = (60.0, 500.0)
    start_min_separation: float = 20.0
    epochs_per_episode: int = 1
    control_nulls: bool = False
    #: epoch mode, rules 2-3: execute every plan through ``geometry.repair_finals`` (the safety
    #: layer the evaluation's "+repair" rows apply), so the policy learns inside it
    safety_layer: bool = False
    #: a world beyond the paper (uavswarm.problems.worlds.WorldConfig: N UAVs, J moving jammers, 3-D);
    #: None: the paper's (4 UAVs, one static jammer, the plane). Epoch mode.
    world: object = None
    #: with a world: how the jammers are observed, "position" (relative position and velocity)
    #: or "bearing" (each UAV's noisy bearing to each jammer: an unknown jammer position)
    jammer_obs: str = "position"
    bearing_noise_deg: float = 5.0
    seed: int = 0
    device: str = "cpu"

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"unknown env mode {self.mode!r}; expected one of {list(MODES)}")
        check_rule(self.rule)
        self.device = check_device(self.device, "EnvConfig.device")
        self.radio = RadioConfig.from_dict(self.radio)
        self.geometry = GeometryConfig.from_dict(self.geometry)
        if self.links not in LINK_MODES:
            raise ValueError(f"EnvConfig.links must be one of {list(LINK_MODES)}, got {self.links!r}")
        if not (isinstance(self.num_envs, int) and self.num_envs >= 1):
            raise ValueError(f"EnvConfig.num_envs must be an int >= 1, got {self.num_envs!r}")
        if not (isinstance(self.epochs_per_episode, int) and self.epochs_per_episode >= 1):
            raise ValueError(f"EnvConfig.epochs_per_episode must be an int >= 1, got {self.epochs_per_episode!r}")
        if self.safety_layer and self.mode != "epoch":
            raise ValueError("safety_layer=True needs mode='epoch' (it repairs whole-epoch plans)")
        if self.control_nulls and self.mode != "timeslot":
            raise ValueError("control_nulls=True needs mode='timeslot' (the epoch mode points the nulls at the jammer)")
        if self.jammer_obs not in JAMMER_OBS:
            raise ValueError(f"EnvConfig.jammer_obs must be one of {list(JAMMER_OBS)}, got {self.jammer_obs!r}")
        if not (isinstance(self.bearing_noise_deg, (int, float)) and 0.0 <= self.bearing_noise_deg <= 180.0):
            raise ValueError(f"EnvConfig.bearing_noise_deg must lie in [0, 180], got {self.bearing_noise_deg!r}")
        if self.world is not None:
            from uavswarm.problems.worlds import WorldConfig

            if isinstance(self.world, dict):
                self.world = WorldConfig(**self.world)
            if not isinstance(self.world, WorldConfig):
                raise TypeError(
                    "EnvConfig.world must be a uavswarm.problems.worlds.WorldConfig or None, "
                    f"got {type(self.world).__name__}"
                )
            if self.control_nulls and self.world.altitude_m is not None:
                raise ValueError(
                    "control_nulls=True: the controlled nulls are azimuths in the plane; a 3-D world's "
                    "nulls point at the strongest jammer in elevation too"
                )
            if not (self.random_starts and self.random_jammer):
                raise ValueError("a world draws its own scenes: random_starts=random_jammer=True")
        elif self.jammer_obs != "position":
            raise ValueError("jammer_obs='bearing' observes a world's jammers: set EnvConfig.world")

    @property
    def n_uavs(self) -> int:
        return len(self.fixed_starts) if self.world is None else self.world.n_uavs

    def world_geometry(self) -> GeometryConfig:
        """The geometry the environment flies: the configured one, or the world's (scaled with N, 3-D)."""
        return self.geometry if self.world is None else self.world.geometry(self.geometry)

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        d["radio"], d["geometry"] = self.radio.to_dict(), self.geometry.to_dict()
        d["fixed_starts"], d["fixed_jammer"] = [list(p) for p in self.fixed_starts], list(self.fixed_jammer)
        if self.world is None:  # the paper's environment: its settings (and the shipped policies' keys) as before
            for key in ("world", "jammer_obs", "bearing_noise_deg"):
                del d[key]
        else:
            d["world"] = self.world.to_dict()
        return d


class SwarmEnvCore:
    """The batched environment: E swarms, torch tensors in and out (no front-end conventions)."""

    def __init__(self, cfg: EnvConfig):
        threads.ensure()
        self.cfg = cfg
        self.world = cfg.world
        self.geometry = cfg.world_geometry()
        self.radio = cfg.radio
        self.device = torch.device(cfg.device)
        self.num_envs, self.n = cfg.num_envs, cfg.n_uavs
        self.dims = self.geometry.dims
        self.steps_per_epoch = self.geometry.timeslots - 1
        self.max_episode_length = 1 if cfg.mode == "epoch" else self.steps_per_epoch * cfg.epochs_per_episode
        self.num_actions = self.dims * self.n + (self.n if cfg.control_nulls else 0)
        self.generator = torch.Generator(device=self.device).manual_seed(cfg.seed)
        e, n, dev = self.num_envs, self.n, self.device
        self.starts = torch.zeros(e, n, self.dims, device=dev)  # start of the current epoch
        self.pos = torch.zeros(e, n, self.dims, device=dev)  # current positions
        self.nulls = torch.zeros(e, n, device=dev)
        self.motion = self.jammer_path = None  # the paper's jammer stays
        if self.world is None:
            self.jammer = torch.zeros(e, 2, device=dev)
        else:  # [E, J, D], and a random motion's paths [E, T, J, D]
            self.motion = self.world.jammer_motion()
            self.jammer = torch.zeros(e, self.world.n_jammers, self.dims, device=dev)
            # epoch mode: a random motion's path over the epoch; timeslot mode: every motion's path over the
            # episode's timeslots (a reactive jammer's is made step by step, toward the swarm it sees)
            slots = self.geometry.timeslots if cfg.mode == "epoch" else self.max_episode_length + 1
            keep = self.motion.random if cfg.mode == "epoch" else not self.motion.reactive
            self.jammer_path = torch.zeros(e, slots, self.world.n_jammers, self.dims, device=dev) if keep else None
        self.t = torch.zeros(e, dtype=torch.long, device=dev)  # step within the episode
        self.epoch_reward = torch.zeros(e, device=dev)  # timeslot mode: the current epoch's rewards so far
        self._first = None
        self._fixed_starts = torch.tensor(cfg.fixed_starts, dtype=torch.float32, device=dev)
        self._fixed_jammer = torch.tensor(cfg.fixed_jammer, dtype=torch.float32, device=dev)
        self.reset(torch.arange(e, device=dev))

    # -- sampling ------------------------------------------------------------------------------
    def seed(self, seed: int) -> None:
        self.generator.manual_seed(seed)

    def _sample_starts(self, k: int) -> torch.Tensor:
        if not self.cfg.random_starts:
            return self._fixed_starts.expand(k, -1, -1).clone()
        return self.geometry.start_cell.sample_separated(
            k, self.n, self.cfg.start_min_separation, generator=self.generator, device=self.device
        )

    def _sample_jammer(self, k: int) -> torch.Tensor:
        if not self.cfg.random_jammer:
            return self._fixed_jammer.expand(k, -1).clone()
        lo, hi = self.geometry.jammer_x_range_m
        x = lo + (hi - lo) * torch.rand(k, generator=self.generator, device=self.device)
        return torch.stack([x, torch.full_like(x, self.geometry.jammer_y_m)], -1)

    def reset(self, env_ids: torch.Tensor | None = None) -> None:
        """Reset the given environments (distinct ids; all when None)."""
        if env_ids is None:
            env_ids = torch.arange(self.num_envs, device=self.device)
        if env_ids.numel() == 0:
            return
        k = env_ids.numel()
        ids = slice(None) if k == self.num_envs else env_ids  # every env (each episode is one step): no scatter
        if self.world is None:
            starts, jammer = self._sample_starts(k), self._sample_jammer(k)
            nulls = nulls_toward(starts, jammer)
        else:
            starts, jammer, path = self.world.draw(
                k, self.geometry, self.cfg.start_min_separation, generator=self.generator, device=self.device
            )
            if self.cfg.mode == "timeslot" and self.jammer_path is not None:  # the whole episode's path
                path = self.motion.path(
                    jammer,
                    self.jammer_path.shape[1],
                    self.geometry.timeslot_s,
                    generator=self.generator if self.motion.random else None,
                )
            if path is not None:
                self.jammer_path[ids] = path
            nulls = nulls_at_strongest(starts, jammer, self.radio)
        self.starts[ids] = starts
        self.pos[ids] = starts
        self.jammer[ids] = jammer
        self.t[ids] = 0
        self.epoch_reward[ids] = 0.0
        self.nulls[ids] = nulls
        self._first = None  # metrics of the current formation, cached by observations()

    _STATE = ("starts", "pos", "nulls", "jammer", "t")

    def _state_keys(self) -> tuple[str, ...]:
        return self._STATE + (("jammer_path",) if self.jammer_path is not None else ())

    def state(self, env_ids: torch.Tensor) -> dict[str, torch.Tensor]:
        """A copy of the given environments' state (see :meth:`set_state`)."""
        return {k: getattr(self, k)[env_ids].clone() for k in self._state_keys() + ("epoch_reward",)}

    def set_state(self, env_ids: torch.Tensor, state: dict[str, torch.Tensor]) -> None:
        """Set the given environments' state (the keys of :meth:`state`; ``epoch_reward``, the
        closed loop's rewards so far in the current epoch, is 0 when left out: a state at an
        epoch's start)."""
        for k in self._state_keys():
            getattr(self, k)[env_ids] = state[k]
        self.epoch_reward[env_ids] = state["epoch_reward"] if "epoch_reward" in state else 0.0

    def problem(self, env_ids=None) -> EpochProblem:
        """The epoch problems the environments face now (their starts, jammers and the world's motion)."""
        if self.world is not None and self.cfg.mode == "timeslot":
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
        )

    # -- geometry of the current epoch ------------------------------------------------------------
    def _epoch_index(self) -> torch.Tensor:
        return torch.div(self.t, self.steps_per_epoch, rounding_mode="floor")

    def _shift(self) -> torch.Tensor:
        return self._epoch_index().to(torch.float32) * self.geometry.corridor_shift_m  # [E]

    # -- observations ----------------------------------------------------------------------------
    def observations(self) -> dict[str, torch.Tensor]:
        """The ``policy`` and ``critic`` observation groups of every environment."""
        if self.world is not None:
            obs, first = self._observe_world()
            self._first = first
            return obs
        obs, first = self.observe(self.pos, self.nulls, self.jammer, self.t)
        if self.cfg.mode == "epoch":  # the nulls point at the jammer: these are timeslot 0 of the epoch
            self._first = first
        return obs

    def observe(self, pos, nulls, jammer, t):
        """Observations of arbitrary states: pos [B, N, 2], nulls [B, N], jammer [B, 2], t [B]
        (steps into the episode). Returns (groups, (fitness, c_avg, c_min) of the formation)."""
        shift = torch.div(t, self.steps_per_epoch, rounding_mode="floor").to(pos.dtype) * self.geometry.corridor_shift_m
        m = link_metrics(pos, nulls, jammer, self.radio, self.cfg.links, validate=False)
        parts = self._swarm_parts(pos, nulls, shift) + [
            (jammer - pos.mean(1)) / 1000.0,
            torch.log10(1.0 + m.capacity_links) / 10.0,
        ]
        if self.cfg.mode == "timeslot":
            phase = (t % self.steps_per_epoch).to(pos.dtype) / self.steps_per_epoch
            parts.append(phase.unsqueeze(-1) * 2 - 1)
        return self._groups(parts, m), (m.fitness, m.c_avg, m.c_min)

    def _swarm_parts(self, pos, nulls, shift=None) -> list:
        """The observation's first parts, in every layout: the UAVs' x, y (and z in 3-D) mapped to
        [-1, 1] over the corridor (x counted from the start cell, shifted by ``shift`` [B] m per
        epoch), then their nulls' cos and sin."""
        g = self.geometry
        span_x = g.target_cell.x_max - g.start_cell.x_min
        span_y = g.start_cell.y_max - g.start_cell.y_min
        x0 = g.start_cell.x_min if shift is None else (g.start_cell.x_min + shift).unsqueeze(-1)
        parts = [(pos[..., 0] - x0) / span_x * 2 - 1, (pos[..., 1] - g.start_cell.y_min) / span_y * 2 - 1]
        if pos.shape[-1] == 3:
            z0, z1 = g.altitude_m
            parts.append((pos[..., 2] - z0) / max(z1 - z0, 1e-9) * 2 - 1)
        rad = torch.deg2rad(nulls)
        return parts + [torch.cos(rad), torch.sin(rad)]

    @staticmethod
    def _groups(parts: list, m) -> dict[str, torch.Tensor]:
        """The ``policy`` group (the parts, flattened per environment) and the ``critic`` group
        (that, log10(1 + F) / 20 and each UAV's jammer power / 100 dBm)."""
        b = parts[0].shape[0]
        policy = torch.cat([p.reshape(b, -1) for p in parts], dim=-1)
        critic = torch.cat(
            [policy, (torch.log10(1.0 + m.fitness) / 20.0).unsqueeze(-1), m.interference_dbm / 100.0], -1
        )
        return {"policy": policy, "critic": critic}

    def _observe_world(self):
        """A world's observation groups (the layout of the module docstring) and the metrics of
        the start formation (timeslot 0 of the epoch)."""
        b = self.num_envs
        pos, jam = self.pos, self.jammer
        closed = self.cfg.mode == "timeslot"
        parts = self._swarm_parts(pos, self.nulls, self._shift() if closed else None)
        if self.cfg.jammer_obs == "position":  # (an epoch observation: pos are the starts)
            vel = (
                (self._jammers_next(pos) - jam) / self.geometry.timeslot_s
                if closed
                else jammer_velocity(self.problem())
            )
            rel = (jam - pos.mean(1, keepdim=True)) / 1000.0
            parts.append(torch.cat([rel, vel / 50.0], -1).reshape(b, -1))  # per jammer: relative position, velocity
        else:
            delta = jam.unsqueeze(1) - pos.unsqueeze(2)  # [E, N, J, D]: UAV -> jammer
            bearing = torch.atan2(delta[..., 1], delta[..., 0])
            noise = torch.randn(bearing.shape, generator=self.generator, device=self.device)
            bearing = bearing + torch.deg2rad(torch.tensor(self.cfg.bearing_noise_deg, device=self.device)) * noise
            parts.append(torch.stack([torch.cos(bearing), torch.sin(bearing)], -1).transpose(1, 2).reshape(b, -1))
        nulls = self.nulls if self.cfg.control_nulls else "strongest"
        m = link_metrics(pos, nulls, jam, self.radio, self.cfg.links, multi_jammer=True, validate=False)
        parts.append(torch.log10(1.0 + m.capacity_links) / 10.0)
        if closed:
            parts.append(((self.t % self.steps_per_epoch).to(pos.dtype) / self.steps_per_epoch).unsqueeze(-1) * 2 - 1)
        return self._groups(parts, m), (m.fitness, m.c_avg, m.c_min)

    def _jammers_next(self, pos: torch.Tensor) -> torch.Tensor:
        """Timeslot mode in a world: where the jammers are one timeslot after now [E, J, D]: on
        their episode's path, or (reactive) a step toward the swarm's centroid ``pos`` [E, N, D]
        now (as in the epoch's scorer: during timeslot t, toward the centroid at t)."""
        if self.jammer_path is not None:  # (past the horizon, the path's last point)
            return self.jammer_path[
                torch.arange(self.num_envs, device=self.device), (self.t + 1).clamp_max(self.jammer_path.shape[1] - 1)
            ]
        hover = pos.unsqueeze(1).unsqueeze(1).expand(-1, 1, 2, -1, -1)  # [E, 1, 2, N, D]
        return self.motion.path(self.jammer, 2, self.geometry.timeslot_s, swarm=hover)[:, 0, 1]

    @property
    def obs_dims(self) -> dict[str, int]:
        n = self.n
        if self.world is not None:
            j, d = self.world.n_jammers, self.dims
            per_jammer = 2 * d if self.cfg.jammer_obs == "position" else 2 * n
            pol = d * n + 2 * n + j * per_jammer + n * (n - 1) + (1 if self.cfg.mode == "timeslot" else 0)
            return {"policy": pol, "critic": pol + 1 + n}
        pol = 4 * n + 2 + n * (n - 1) + (1 if self.cfg.mode == "timeslot" else 0)
        return {"policy": pol, "critic": pol + 1 + n}

    # -- stepping --------------------------------------------------------------------------------
    def _action_bounds(self, dtype=torch.float32, device=None):
        lo, hi = self.geometry.bounds(self.geometry.target_cell)  # the target cell (and the altitude band)
        return (
            torch.tensor(lo, dtype=dtype, device=device or self.device),
            torch.tensor(hi, dtype=dtype, device=device or self.device),
        )

    def finals_from_action(self, actions: torch.Tensor) -> torch.Tensor:
        """Epoch mode: actions [E, D N] in [-1, 1] -> finals [E, N, D] in the target cell (D = 2, or 3 in 3-D)."""
        lo, hi = self._action_bounds()
        d = self.dims
        a = actions[:, : d * self.n].clamp(-1.0, 1.0).view(-1, self.n, d)
        return lo + (a + 1.0) * 0.5 * (hi - lo)

    def action_from_finals(self, finals: torch.Tensor) -> torch.Tensor:
        """The inverse of :meth:`finals_from_action` (for behaviour cloning): [..., N, D] -> [..., D N]."""
        lo, hi = self._action_bounds(finals.dtype, finals.device)
        return ((finals - lo) / (hi - lo) * 2.0 - 1.0).flatten(-2)

    def step(self, actions: torch.Tensor):
        """Apply actions [E, num_actions]. Returns (reward [E], terminated [E], truncated [E],
        info) where info holds per-env fitness, c_avg, c_min, violation (this step). Finished
        environments are *not* reset here; front ends decide when (see :meth:`reset`)."""
        if actions.shape != (self.num_envs, self.num_actions):
            raise ValueError(f"actions must have shape {(self.num_envs, self.num_actions)}, got {tuple(actions.shape)}")
        actions = actions.to(self.device, torch.float32)
        if not bool(torch.isfinite(actions).all()):
            raise ValueError("actions contain NaN or infinite values")
        if self.cfg.mode == "epoch":
            return self._step_epoch(actions)
        return self._step_timeslot(actions)

    def _step_epoch(self, actions):
        prob = self.problem()
        finals = prob.within_reach(self.finals_from_action(actions))  # the speed limit binds the plan
        if self.cfg.safety_layer and self.cfg.rule > 1:
            finals = repair_plan(prob, finals)
        sc = score_finals(prob, finals, first=self._first)
        reward = torch.log10(1.0 + sc.fitness) * sc.feasible
        self.pos[:] = finals
        # (an epoch episode ends here: these nulls are only read through state(), at the start jammers)
        self.nulls[:] = (
            nulls_toward(finals, self.jammer)
            if self.world is None
            else nulls_at_strongest(finals, self.jammer, self.radio)
        )
        self.t += 1
        self._first = None
        done = torch.ones(self.num_envs, dtype=torch.bool, device=self.device)
        info = {"fitness": sc.fitness, "c_avg": sc.c_avg, "c_min": sc.c_min, "violation": ~sc.feasible}
        return reward, done, torch.zeros_like(done), info

    def _step_timeslot(self, actions):
        g, n, d = self.geometry, self.n, self.dims
        step = g.max_step_m
        disp = actions[:, : d * n].clamp(-1.0, 1.0).view(-1, n, d) * step
        length = torch.linalg.vector_norm(disp, dim=-1, keepdim=True)
        disp = disp * torch.clamp_max(step / length.clamp_min(1e-9), 1.0)
        shift = self._shift()
        lo = [g.start_cell.x_min + shift, torch.full_like(shift, g.start_cell.y_min)]
        hi = [g.target_cell.x_max + shift, torch.full_like(shift, g.target_cell.y_max)]
        if d == 3:  # the altitude band
            lo, hi = lo + [torch.full_like(shift, g.altitude_m[0])], hi + [torch.full_like(shift, g.altitude_m[1])]
        lo, hi = torch.stack(lo, -1).unsqueeze(1), torch.stack(hi, -1).unsqueeze(1)
        old = self.pos
        new = torch.maximum(torch.minimum(old + disp, hi), lo)
        jam = self.jammer if self.world is None else self._jammers_next(old)  # the jammers at the new timeslot
        if self.cfg.control_nulls:
            nulls = actions[:, d * n :].clamp(-1.0, 1.0) * 180.0
        elif self.world is None:
            nulls = nulls_toward(new, jam)
        else:
            nulls = nulls_at_strongest(new, jam, self.radio)
        if self.world is None:
            m = link_metrics(new, nulls, jam, self.radio, self.cfg.links, validate=False, keep_links=False)
        else:
            m = link_metrics(
                new,
                nulls if self.cfg.control_nulls else "strongest",
                jam,
                self.radio,
                self.cfg.links,
                multi_jammer=True,
                validate=False,
                keep_links=False,
            )
        phase = self.t % self.steps_per_epoch + 1  # timeslot reached, 1..5
        epoch_end = phase == self.steps_per_epoch
        violation = torch.zeros(self.num_envs, dtype=torch.bool, device=self.device)
        sep = self.radio.min_separation_m
        if self.cfg.rule == 3:
            rep = check_collisions(torch.stack([old, new], 1), 3, sep, continuous=self.cfg.continuous_rule3)
            violation |= rep.violated
        if self.cfg.rule == 2:
            violation |= epoch_end & check_collisions(new.unsqueeze(1), 2, sep).violated
        tx = g.target_cell.x_min + shift
        outside = epoch_end & (new[..., 0] < tx.unsqueeze(-1) - 1e-4).any(-1)  # the epoch's target not reached
        failed = violation | outside
        # a failed epoch returns 0, as the epoch mode's reward of a failed plan: its failing step
        # takes back the epoch's earlier rewards (otherwise failing at an epoch's end costs one step)
        reward = torch.where(failed, -self.epoch_reward, torch.log10(1.0 + m.fitness))
        self.epoch_reward[:] = torch.where(failed | epoch_end, 0.0, self.epoch_reward + reward)
        self.pos[:] = new
        self.nulls[:] = nulls
        self.jammer[:] = jam
        self.t += 1
        self.starts[:] = torch.where(epoch_end.view(-1, 1, 1), new, self.starts)
        self._first = None
        horizon = self.t >= self.max_episode_length
        terminated = failed
        truncated = horizon & ~failed
        info = {"fitness": m.fitness, "c_avg": m.c_avg, "c_min": m.c_min, "violation": failed}
        return reward, terminated, truncated, info


# ----------------------------------------------------------------------------------------------
# rsl-rl front end


class RslRlVecEnv(VecEnv):
    """rsl-rl ``VecEnv`` over the core: resets in the constructor, auto-resets inside ``step``
    (the returned observations are post-reset), ``extras["time_outs"]`` and ``extras["log"]``."""

    def __init__(self, cfg: EnvConfig):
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
    """gymnasium's ``max_episode_steps`` in terms of the environment's own horizon: 1 in epoch
    mode (one decision per episode); in timeslot mode a multiple of the 5 steps of an epoch,
    which sets ``epochs_per_episode``. Anything else raises, naming the value (in place)."""
    steps = cfg_kwargs.pop("max_episode_steps", None)
    if steps is None:
        return
    mode = cfg_kwargs.get("mode", "epoch")
    per_epoch = GeometryConfig.from_dict(cfg_kwargs.get("geometry", GeometryConfig())).timeslots - 1
    if mode == "epoch":
        if steps != 1:
            raise ValueError(f"max_episode_steps={steps!r}: an epoch-mode episode is one decision (1 step)")
        return
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < per_epoch or steps % per_epoch:
        raise ValueError(f"max_episode_steps={steps!r}: timeslot-mode episodes last whole epochs of {per_epoch} steps")
    if cfg_kwargs.setdefault("epochs_per_episode", steps // per_epoch) != steps // per_epoch:
        raise ValueError(
            f"max_episode_steps={steps} disagrees with epochs_per_episode={cfg_kwargs['epochs_per_episode']}"
        )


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
