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
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import torch

__all__ = ["Motion", "Static", "ConstantVelocity", "Patrol", "RandomWalk", "Reactive", "MOTIONS", "motion_from_dict"]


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
    d = dict(d or {"model": "static"})
    name = d.pop("model", None)
    if name not in MOTIONS:
        raise ValueError(f"model: unknown jammer motion {name!r}; expected one of {list(MOTIONS)}")
    cls = MOTIONS[name]
    fields = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(d) - fields)
    if unknown:
        raise ValueError(f"unknown key(s) {unknown} for jammer motion {name!r}; expected some of {sorted(fields)}")
    return cls(
        **{
            k: tuple(tuple(x) if isinstance(x, (list, tuple)) else x for x in v) if isinstance(v, (list, tuple)) else v
            for k, v in d.items()
        }
    )
