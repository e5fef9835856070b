"""uavswarm.physics.jammers: how jammers move over an epoch (one registry of motion models).

A motion model turns the jammers' positions at t = 0, ``[S, J, 2]`` (metres; ``[S, J, 3]`` in
3-D, where every model but ``reactive`` moves horizontally), into their positions at every
timeslot, ``[S, T, J, 2 | 3]``, so that an epoch's plan faces each jammer where
it is at each timeslot (:class:`uavswarm.problems.epoch.EpochProblem` scores with it). Timeslot t is
``t * dt`` seconds into the epoch (``GeometryConfig.timeslot_s``); t = 0 is the initial position.

- ``static``: the jammers stay (the paper).
- ``constant_velocity``: ``j_t = j_0 + v t dt``.
- ``patrol``: a closed loop through waypoints given as offsets from each jammer's start
  (start -> start + w_1 -> ... -> start + w_K -> start), flown at a constant speed.
- ``random_walk``: each timeslot a velocity drawn N(0, sigma^2) per axis, its norm capped at
  ``max_speed_mps``; draws from an explicit ``torch.Generator``.
- ``reactive``: the jammer closes on the swarm: during timeslot t it moves toward the swarm's
  centroid at timeslot t by at most ``speed_mps * dt`` (and never past it). Its path depends on
  the plan, so the scorer computes it per candidate plan (``path(..., swarm=trajectories)``).

``motion_from_dict({"model": "patrol", "speed_mps": 15, "waypoints": [[150, 0]]})`` builds one
from a config mapping; an unknown model or key raises, naming the known ones.

Beside the motions, one registry of **power schedules** (:data:`POWERS`): how each jammer's transmit
power changes, as an offset in dB from ``RadioConfig.jammer_power_dbm``, ``[S, T, J]`` over the
timeslots (``Power.offsets``), drawn from the same explicit generator:

- ``constant``: ``offset_db`` all along (0: the paper).
- ``ramp``: from 0 dB, ``rate_db_per_s`` from ``start_s`` on (plus a uniform ``start_jitter_s``
  drawn per scene and jammer: a ramp that starts without warning), clamped to
  [``min_db``, ``max_db``].
- ``duty``: on/off duty cycles of ``period_s``, on for ``on_fraction`` of it at 0 dB, off at
  ``off_db``; with ``random_phase`` each scene's and jammer's phase is drawn uniformly.
- ``reactive``: the jammer raises its power when the swarm's links recover: after each timeslot
  whose C_min reaches ``threshold_bps`` it adds ``step_db`` (up to ``max_db``), after any other it
  takes off ``decay_db`` (down to ``min_db``). It follows the plan, so the scorer computes it per
  candidate (``Power.react``).

``power_from_dict({"model": "duty", "period_s": 4.46})`` builds one; unknown names and keys raise.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import torch

__all__ = [
    "Motion",
    "Static",
    "ConstantVelocity",
    "Patrol",
    "RandomWalk",
    "Reactive",
    "MOTIONS",
    "motion_from_dict",
    "Power",
    "ConstantPower",
    "RampPower",
    "DutyPower",
    "ReactivePower",
    "POWERS",
    "power_from_dict",
]


def _finite_pair(v, name: str) -> tuple[float, float]:
    try:
        x, y = (float(c) for c in v)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected two numbers [x, y] in metres, got {v!r}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError(f"{name}: expected finite numbers, got {v!r}")
    return (x, y)


def _positive(v, name: str, allow_zero: bool = False) -> float:
    if (
        isinstance(v, bool)
        or not isinstance(v, (int, float))
        or not math.isfinite(v)
        or v < 0
        or (v == 0 and not allow_zero)
    ):
        raise ValueError(f"{name}: expected a {'non-negative' if allow_zero else 'positive'} number, got {v!r}")
    return float(v)


@dataclass(frozen=True)
class Motion:
    """Base of the motion models: ``path(initial, timeslots, dt, ...)`` -> positions per timeslot."""

    name: ClassVar[str] = ""
    #: the path depends on the plan (computed per candidate by the scorer)
    reactive: ClassVar[bool] = False
    #: the path is drawn at random (``path`` needs a generator)
    random: ClassVar[bool] = False

    def path(
        self,
        initial: torch.Tensor,
        timeslots: int,
        dt: float,
        *,
        generator: torch.Generator | None = None,
        swarm: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """initial [S, J, 2] -> [S, T, J, 2] (``reactive``: swarm [S, P, T, N, 2] -> [S, P, T, J, 2])."""
        initial = torch.as_tensor(initial)
        if initial.dim() != 3 or initial.shape[-1] not in (2, 3):
            raise ValueError(
                f"initial jammer positions must have shape [S, J, 2] (or [S, J, 3] in 3-D), got {tuple(initial.shape)}"
            )
        if not (isinstance(timeslots, int) and timeslots >= 1):
            raise ValueError(f"timeslots must be an int >= 1, got {timeslots!r}")
        if self.random and generator is None:
            raise ValueError(f"motion {self.name!r} draws its path at random: pass generator=torch.Generator(...)")
        if self.reactive and swarm is None:
            raise ValueError(f"motion {self.name!r} follows the swarm: pass swarm=trajectories [S, P, T, N, 2]")
        return self._path(initial, timeslots, float(dt), generator, swarm)

    def _path(self, initial, timeslots, dt, generator, swarm):  # pragma: no cover - abstract
        raise NotImplementedError

    def to_dict(self) -> dict:
        return {"model": self.name, **{k: _plain(v) for k, v in dataclasses.asdict(self).items()}}


def _plain(v):
    return [_plain(x) for x in v] if isinstance(v, (list, tuple)) else v


def _horizontal(v: torch.Tensor, initial: torch.Tensor) -> torch.Tensor:
    """A horizontal offset [..., 2] as one of ``initial``'s coordinates ([..., 3] in 3-D: z = 0)."""
    if initial.shape[-1] == 3:
        return torch.cat([v, torch.zeros_like(v[..., :1])], -1)
    return v


def _times(initial: torch.Tensor, timeslots: int, dt: float) -> torch.Tensor:
    return torch.arange(timeslots, dtype=initial.dtype, device=initial.device) * dt  # [T] seconds


@dataclass(frozen=True)
class Static(Motion):
    name: ClassVar[str] = "static"

    def _path(self, initial, timeslots, dt, generator, swarm):
        return initial.unsqueeze(1).expand(-1, timeslots, -1, -1).clone()


@dataclass(frozen=True)
class ConstantVelocity(Motion):
    name: ClassVar[str] = "constant_velocity"
    velocity_mps: tuple = (10.0, 0.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "velocity_mps", _finite_pair(self.velocity_mps, "velocity_mps"))

    def _path(self, initial, timeslots, dt, generator, swarm):
        v = _horizontal(torch.tensor(self.velocity_mps, dtype=initial.dtype, device=initial.device), initial)
        return initial.unsqueeze(1) + _times(initial, timeslots, dt).view(1, -1, 1, 1) * v


@dataclass(frozen=True)
class Patrol(Motion):
    name: ClassVar[str] = "patrol"
    #: corners of the loop as offsets (m) from each jammer's start; the loop closes back at the start
    waypoints: tuple = ((150.0, 0.0),)
    speed_mps: float = 15.0

    def __post_init__(self) -> None:
        if not isinstance(self.waypoints, (list, tuple)) or not self.waypoints:
            raise ValueError(f"waypoints: expected a non-empty list of [dx, dy] offsets, got {self.waypoints!r}")
        wp = tuple(_finite_pair(w, f"waypoints[{i}]") for i, w in enumerate(self.waypoints))
        object.__setattr__(self, "waypoints", wp)
        _positive(self.speed_mps, "speed_mps")
        if self.loop_length_m() <= 0.0:
            raise ValueError(f"waypoints: the loop {list(wp)} has zero length")

    def corners(self) -> list[tuple[float, float]]:
        return [(0.0, 0.0), *self.waypoints, (0.0, 0.0)]

    def loop_length_m(self) -> float:
        c = self.corners()
        return sum(math.dist(a, b) for a, b in zip(c[:-1], c[1:]))

    def _path(self, initial, timeslots, dt, generator, swarm):
        c = torch.tensor(self.corners(), dtype=initial.dtype, device=initial.device)  # [K+2, 2]
        seg = c[1:] - c[:-1]
        seg_len = torch.linalg.vector_norm(seg, dim=-1)
        ends = torch.cumsum(seg_len, 0)  # arclength at each segment's end
        s = torch.remainder(_times(initial, timeslots, dt) * self.speed_mps, ends[-1])  # [T]
        k = torch.searchsorted(ends, s, right=True).clamp_max(seg.shape[0] - 1)  # the segment each s lies on
        before = ends[k] - seg_len[k]
        frac = ((s - before) / seg_len[k].clamp_min(1e-12)).unsqueeze(-1)
        offset = _horizontal(c[k] + frac * seg[k], initial)  # [T, D]
        return initial.unsqueeze(1) + offset.view(1, -1, 1, initial.shape[-1])


@dataclass(frozen=True)
class RandomWalk(Motion):
    name: ClassVar[str] = "random_walk"
    random: ClassVar[bool] = True
    #: standard deviation of each velocity component, drawn anew every timeslot (m/s)
    sigma_mps: float = 10.0
    max_speed_mps: float = 20.0

    def __post_init__(self) -> None:
        _positive(self.sigma_mps, "sigma_mps")
        _positive(self.max_speed_mps, "max_speed_mps")

    def _path(self, initial, timeslots, dt, generator, swarm):
        s, j = initial.shape[:2]
        v = (
            torch.randn(
                s, max(timeslots - 1, 0), j, 2, generator=generator, dtype=initial.dtype, device=generator.device
            ).to(initial.device)
            * self.sigma_mps
        )
        speed = torch.linalg.vector_norm(v, dim=-1, keepdim=True)
        v = _horizontal(v * (self.max_speed_mps / speed.clamp_min(1e-12)).clamp_max(1.0), initial)
        steps = torch.cat([torch.zeros_like(initial).unsqueeze(1), v * dt], dim=1)
        return initial.unsqueeze(1) + torch.cumsum(steps, dim=1)


@dataclass(frozen=True)
class Reactive(Motion):
    name: ClassVar[str] = "reactive"
    reactive: ClassVar[bool] = True
    speed_mps: float = 20.0

    def __post_init__(self) -> None:
        _positive(self.speed_mps, "speed_mps")

    def _path(self, initial, timeslots, dt, generator, swarm):
        d = initial.shape[-1]
        if (
            swarm.dim() != 5
            or swarm.shape[0] != initial.shape[0]
            or swarm.shape[2] != timeslots
            or swarm.shape[-1] != d
        ):
            raise ValueError(
                f"swarm must have shape [S={initial.shape[0]}, P, T={timeslots}, N, {d}], got {tuple(swarm.shape)}"
            )
        centroid = swarm.mean(dim=-2)  # [S, P, T, 2]
        step = self.speed_mps * dt
        j = initial.unsqueeze(1).expand(-1, swarm.shape[1], -1, -1).to(swarm.dtype)  # [S, P, J, 2]
        out = [j]
        for t in range(timeslots - 1):  # during timeslot t, toward the centroid at t, never past it
            d = centroid[:, :, t].unsqueeze(-2) - j
            dist = torch.linalg.vector_norm(d, dim=-1, keepdim=True)
            j = j + d * (step / dist.clamp_min(1e-12)).clamp_max(1.0)
            out.append(j)
        return torch.stack(out, dim=2)


MOTIONS: dict[str, type[Motion]] = {m.name: m for m in (Static, ConstantVelocity, Patrol, RandomWalk, Reactive)}


def motion_from_dict(d: Mapping[str, Any] | Motion | None) -> Motion:
    """A motion model from ``{"model": name, **its fields}`` (None: static); unknown names and keys raise."""
    if isinstance(d, Motion):
        return d
    return _from_dict(d, MOTIONS, "static", "jammer motion")


def _from_dict(d, table: dict, default: str, what: str):
    d = dict(d or {"model": default})
    name = d.pop("model", None)
    if name not in table:
        raise ValueError(f"model: unknown {what} {name!r}; expected one of {list(table)}")
    cls = table[name]
    fields = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(d) - fields)
    if unknown:
        raise ValueError(f"unknown key(s) {unknown} for {what} {name!r}; expected some of {sorted(fields)}")
    return cls(
        **{
            k: tuple(tuple(x) if isinstance(x, (list, tuple)) else x for x in v) if isinstance(v, (list, tuple)) else v
            for k, v in d.items()
        }
    )


# ----------------------------------------------------------------------------------------------
# power schedules


def _number(v, name: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ValueError(f"{name}: expected a finite number, got {v!r}")
    return float(v)


@dataclass(frozen=True)
class Power:
    """Base of the power schedules: ``offsets(S, J, timeslots, dt, ...)`` -> dB offsets [S, T, J]."""

    name: ClassVar[str] = ""
    #: the schedule follows the swarm's links (computed per candidate plan by the scorer: ``react``)
    reactive: ClassVar[bool] = False
    #: the schedule is drawn at random (``offsets`` needs a generator)
    random: ClassVar[bool] = False

    def offsets(
        self,
        s: int,
        j: int,
        timeslots: int,
        dt: float,
        *,
        generator: torch.Generator | None = None,
        dtype=torch.float32,
        device=None,
    ) -> torch.Tensor:
        """The offsets (dB) of S scenes' J jammers at each of ``timeslots`` timeslots, [S, T, J]
        (timeslot t is ``t dt`` seconds in); a reactive schedule's start, 0 dB, at every timeslot."""
        if not (isinstance(timeslots, int) and timeslots >= 1):
            raise ValueError(f"timeslots must be an int >= 1, got {timeslots!r}")
        if self.random and generator is None:
            raise ValueError(f"power schedule {self.name!r} is drawn at random: pass generator=torch.Generator(...)")
        t = torch.arange(timeslots, dtype=dtype, device=device) * float(dt)
        return self._offsets(s, j, t, generator, dtype, device)

    def _offsets(self, s, j, t, generator, dtype, device):  # pragma: no cover - abstract
        raise NotImplementedError

    def react(self, offset: torch.Tensor, c_min: torch.Tensor) -> torch.Tensor:
        """A reactive schedule's next offsets [..., J] from the current ones and the swarm's C_min
        [...] at the current timeslot."""
        raise ValueError(f"power schedule {self.name!r} does not react to the swarm")

    @property
    def constant_zero(self) -> bool:
        """Whether the jammers keep ``RadioConfig.jammer_power_dbm`` all along (the paper's)."""
        return False

    def to_dict(self) -> dict:
        return {"model": self.name, **{k: _plain(v) for k, v in dataclasses.asdict(self).items()}}


@dataclass(frozen=True)
class ConstantPower(Power):
    name: ClassVar[str] = "constant"
    offset_db: float = 0.0

    def __post_init__(self) -> None:
        _number(self.offset_db, "offset_db")

    @property
    def constant_zero(self) -> bool:
        return self.offset_db == 0.0

    def _offsets(self, s, j, t, generator, dtype, device):
        return torch.full((s, t.numel(), j), float(self.offset_db), dtype=dtype, device=device)


@dataclass(frozen=True)
class RampPower(Power):
    name: ClassVar[str] = "ramp"
    rate_db_per_s: float = 1.0
    start_s: float = 0.0
    start_jitter_s: float = 0.0
    min_db: float = -30.0
    max_db: float = 10.0

    def __post_init__(self) -> None:
        _number(self.rate_db_per_s, "rate_db_per_s")
        _positive(self.start_s, "start_s", allow_zero=True)
        _positive(self.start_jitter_s, "start_jitter_s", allow_zero=True)
        if not _number(self.min_db, "min_db") <= 0.0 <= _number(self.max_db, "max_db"):
            raise ValueError(f"min_db <= 0 <= max_db: the ramp starts at 0 dB, got [{self.min_db}, {self.max_db}]")

    @property
    def random(self) -> bool:  # type: ignore[override]
        return self.start_jitter_s > 0.0

    def _offsets(self, s, j, t, generator, dtype, device):
        t0 = torch.full((s, 1, j), float(self.start_s), dtype=dtype, device=device)
        if self.start_jitter_s > 0.0:
            u = torch.rand(s, 1, j, generator=generator, dtype=dtype, device=generator.device).to(device)
            t0 = t0 + u * self.start_jitter_s
        ramp = (t.view(1, -1, 1) - t0).clamp_min(0.0) * self.rate_db_per_s
        return ramp.clamp(self.min_db, self.max_db)


@dataclass(frozen=True)
class DutyPower(Power):
    name: ClassVar[str] = "duty"
    period_s: float = 6.69
    on_fraction: float = 0.5
    off_db: float = -40.0
    random_phase: bool = True

    def __post_init__(self) -> None:
        _positive(self.period_s, "period_s")
        if not (isinstance(self.on_fraction, (int, float)) and 0.0 <= self.on_fraction <= 1.0):
            raise ValueError(f"on_fraction: expected a number in [0, 1], got {self.on_fraction!r}")
        if _number(self.off_db, "off_db") > 0.0:
            raise ValueError(f"off_db: the off phase is quieter than the on phase (<= 0 dB), got {self.off_db!r}")
        if not isinstance(self.random_phase, bool):
            raise ValueError(f"random_phase: expected true or false, got {self.random_phase!r}")

    @property
    def random(self) -> bool:  # type: ignore[override]
        return self.random_phase

    def _offsets(self, s, j, t, generator, dtype, device):
        phase = torch.zeros(s, 1, j, dtype=dtype, device=device)
        if self.random_phase:
            u = torch.rand(s, 1, j, generator=generator, dtype=dtype, device=generator.device).to(device)
            phase = u * self.period_s
        frac = torch.remainder(t.view(1, -1, 1) + phase, self.period_s) / self.period_s
        return torch.where(frac < self.on_fraction, 0.0, float(self.off_db)).to(dtype)


@dataclass(frozen=True)
class ReactivePower(Power):
    name: ClassVar[str] = "reactive"
    reactive: ClassVar[bool] = True
    threshold_bps: float = 1e6
    step_db: float = 3.0
    decay_db: float = 1.0
    min_db: float = 0.0
    max_db: float = 12.0

    def __post_init__(self) -> None:
        _positive(self.threshold_bps, "threshold_bps", allow_zero=True)
        _positive(self.step_db, "step_db", allow_zero=True)
        _positive(self.decay_db, "decay_db", allow_zero=True)
        if not _number(self.min_db, "min_db") <= 0.0 <= _number(self.max_db, "max_db"):
            raise ValueError(f"min_db <= 0 <= max_db: the jammer starts at 0 dB, got [{self.min_db}, {self.max_db}]")

    def _offsets(self, s, j, t, generator, dtype, device):
        return torch.zeros(s, t.numel(), j, dtype=dtype, device=device)

    def react(self, offset: torch.Tensor, c_min: torch.Tensor) -> torch.Tensor:
        up = (c_min >= self.threshold_bps).unsqueeze(-1)
        return torch.where(up, offset + self.step_db, offset - self.decay_db).clamp(self.min_db, self.max_db)


POWERS: dict[str, type[Power]] = {p.name: p for p in (ConstantPower, RampPower, DutyPower, ReactivePower)}


def power_from_dict(d: Mapping[str, Any] | Power | None) -> Power:
    """A power schedule from ``{"model": name, **its fields}`` (None: constant at 0 dB); unknown names
    and keys raise."""
    if isinstance(d, Power):
        return d
    return _from_dict(d, POWERS, "constant", "jammer power schedule")
