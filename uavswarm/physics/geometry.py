"""uavswarm.physics.geometry: cells and grids, timeslot interpolation, the speed limit, rotation of a
scene (Adaptive Movement Model) and the three collision rules (MODEL.md sections 2-3).

All functions are batched torch functions: any leading dimensions, CPU or CUDA.
Trajectories are ``[..., T, N, 2]`` (timeslot, UAV, xy) in metres.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import torch

from uavswarm._checks import check_keys
from uavswarm._fingerprint import fingerprint
from uavswarm.physics.radio import RadioConfig, check_coordinates, pair_list

__all__ = [
    "Cell",
    "GeometryConfig",
    "sample_separated_box",
    "RULES",
    "interpolate",
    "step_lengths",
    "speed_violations",
    "speed_excess",
    "within_reach",
    "SPEED_RTOL",
    "limit_steps",
    "keep_formation",
    "repair_finals",
    "rotate",
    "AdaptiveFrame",
    "pairwise_distances",
    "closest_approach",
    "CollisionReport",
    "check_collisions",
    "check_rule",
    "repair_finals",
]

RULES = (1, 2, 3)
#: the minimum UAV separation lives in RadioConfig (MODEL.md section 1); this is its default
DEFAULT_MIN_SEPARATION_M: float = RadioConfig.__dataclass_fields__["min_separation_m"].default
#: the version of :func:`repair_finals` per collision rule, bumped when the repair of that rule
#: changes (rule 3's 2: the push-apart at the paths' closest approach); a policy trained inside the
#: safety layer is fingerprinted with it (``workflows.algorithms.ppo.policy_key``)
REPAIR_VERSION: dict[int, int] = {1: 1, 2: 1, 3: 2}


@dataclass(frozen=True)
class Cell:
    """An axis-aligned rectangle [x_min, x_max] x [y_min, y_max] in metres."""

    x_min: float
    x_max: float
    y_min: float
    y_max: float

    def __post_init__(self) -> None:
        vals = (self.x_min, self.x_max, self.y_min, self.y_max)
        if not all(math.isfinite(v) for v in vals):
            raise ValueError(f"Cell bounds must be finite, got {vals}")
        if self.x_max < self.x_min or self.y_max < self.y_min:
            raise ValueError(f"Cell needs x_min <= x_max and y_min <= y_max, got {vals}")

    @property
    def low(self) -> tuple[float, float]:
        return (self.x_min, self.y_min)

    @property
    def high(self) -> tuple[float, float]:
        return (self.x_max, self.y_max)

    def bounds(self, dtype=torch.float32, device=None) -> tuple[torch.Tensor, torch.Tensor]:
        """(low [2], high [2]) tensors."""
        return (torch.tensor(self.low, dtype=dtype, device=device), torch.tensor(self.high, dtype=dtype, device=device))

    def shifted(self, dx: float = 0.0, dy: float = 0.0) -> Cell:
        return Cell(self.x_min + dx, self.x_max + dx, self.y_min + dy, self.y_max + dy)

    def contains(self, points: torch.Tensor, atol: float = 0.0) -> torch.Tensor:
        """Per point [..., 2] -> bool [...]: inside the closed cell (within ``atol``)."""
        x, y = points[..., 0], points[..., 1]
        return (x >= self.x_min - atol) & (x <= self.x_max + atol) & (y >= self.y_min - atol) & (y <= self.y_max + atol)

    def clip(self, points: torch.Tensor) -> torch.Tensor:
        lo, hi = self.bounds(points.dtype, points.device)
        return torch.maximum(torch.minimum(points, hi), lo)

    def grid(self, n: int = 4, dtype=torch.float32, device=None) -> torch.Tensor:
        """The n x n grid including the edges, [n*n, 2], x fastest: for [0,60]^2 and n=4, {0,20,40,60}^2."""
        if not (isinstance(n, int) and n >= 2):
            raise ValueError(f"grid resolution n must be an int >= 2, got {n!r}")
        xs = torch.linspace(self.x_min, self.x_max, n, dtype=dtype, device=device)
        ys = torch.linspace(self.y_min, self.y_max, n, dtype=dtype, device=device)
        gy, gx = torch.meshgrid(ys, xs, indexing="ij")
        return torch.stack([gx.reshape(-1), gy.reshape(-1)], dim=-1)

    def sample(self, *shape: int, generator: torch.Generator | None = None, dtype=torch.float32, device=None):
        """Uniform points in the cell, [*shape, 2]."""
        u = torch.rand(*shape, 2, generator=generator, dtype=dtype, device=device)
        lo, hi = self.bounds(dtype, u.device)
        return lo + u * (hi - lo)

    def sample_separated(
        self,
        k: int,
        n: int,
        min_separation: float,
        *,
        generator: torch.Generator | None = None,
        dtype=torch.float32,
        device=None,
        accept: float = 0.15,
    ) -> torch.Tensor:
        """k formations of n points in the cell, uniform over those with every pair >=
        min_separation apart: [k, n, 2] (exact staged rejection: :func:`sample_separated_box`)."""
        return sample_separated_box(
            k,
            n,
            self.low,
            self.high,
            min_separation,
            generator=generator,
            dtype=dtype,
            device=device,
            accept=accept,
            where=str(self),
        )


def sample_separated_box(
    k: int,
    n: int,
    low,
    high,
    min_separation: float,
    *,
    generator: torch.Generator | None = None,
    dtype=torch.float32,
    device=None,
    accept: float = 0.15,
    where: str | None = None,
) -> torch.Tensor:
    """k formations of n points in the box [low, high] (2 or 3 coordinates: a cell, or a cell and
    an altitude band), uniform over those with every pair >= min_separation apart: [k, n, D].

    Exact rejection sampling, staged: point j is drawn only for the candidates whose first
    j points are already separated, and a candidate is dropped as soon as one pair is too
    close. Every accepted formation passed every pair test on independent uniform draws, so
    accepted formations are uniform over the feasible set, as with joint rejection, at
    about two thirds of the random numbers (joint acceptance is about 14 % for 4 UAVs 20 m
    apart in 60 x 60 m). Candidates are oversampled by the running acceptance rate.
    """
    if not (isinstance(k, int) and k >= 0 and isinstance(n, int) and n >= 1):
        raise ValueError(f"sample_separated needs ints k >= 0 and n >= 1, got k={k!r}, n={n!r}")
    dims = len(low)
    if dims not in (2, 3) or len(high) != dims:
        raise ValueError(f"low and high must both hold 2 or 3 coordinates, got {low!r}, {high!r}")
    out = torch.empty(k, n, dims, dtype=dtype, device=device)
    lo = torch.tensor(low, dtype=dtype, device=out.device)
    span = torch.tensor(high, dtype=dtype, device=out.device) - lo
    s2 = float(min_separation) ** 2
    filled = 0
    for _ in range(100):
        want = k - filled
        if want == 0:
            return out
        m = int(want / accept * 1.3) + 16
        cs: list[list[torch.Tensor]] = []  # per point, its coordinate rows [m_j]: contiguous, so the tests vectorise
        for j in range(n):
            u = torch.rand(dims, cs[0][0].numel() if cs else m, generator=generator, dtype=dtype, device=out.device)
            pj = [u[c].mul_(span[c]).add_(lo[c]) for c in range(dims)]
            if j:
                ok = None
                for pi in cs:
                    d = [a - b for a, b in zip(pj, pi)]
                    d2 = d[0].mul_(d[0])
                    for c in d[1:]:
                        d2 = d2.add_(c.mul_(c))
                    good = d2 >= s2
                    ok = good if ok is None else ok.logical_and_(good)
                keep = ok.nonzero().squeeze(-1)
                cs = [[c.index_select(0, keep) for c in pi] for pi in cs] + [[c.index_select(0, keep) for c in pj]]
            else:
                cs = [pj]
        got = min(want, cs[0][0].numel())
        out[filled : filled + got] = torch.stack([torch.stack(pi, -1) for pi in cs], -2)[:got]
        filled += got
        if filled < k:
            accept = max(0.01, 0.5 * accept + 0.5 * cs[0][0].numel() / m)
    if filled == k:
        return out
    raise ValueError(f"could not place {n} points {min_separation} m apart in {where or (tuple(low), tuple(high))}")


@dataclass(frozen=True)
class GeometryConfig:
    """Epoch geometry of the released scenario 3 (MODEL.md section 2)."""

    timeslots: int = 6
    timeslot_s: float = 2.23
    max_speed_mps: float = 20.0
    start_cell: Cell = field(default_factory=lambda: Cell(0.0, 60.0, 0.0, 60.0))
    target_cell: Cell = field(default_factory=lambda: Cell(60.0, 120.0, 0.0, 60.0))
    #: the corridor advances by one cell per epoch in a multi-epoch mission
    corridor_shift_m: float = 60.0
    grid_n: int = 4
    jammer_y_m: float = 500.0
    jammer_x_range_m: tuple[float, float] = (0.0, 120.0)
    #: 3-D flight: the altitude band (z_min, z_max) in metres every UAV stays in; None: the
    #: paper's plane (positions [..., N, 2]). The cells bound x and y either way.
    altitude_m: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if self.altitude_m is not None:
            try:
                lo, hi = (float(v) for v in self.altitude_m)
            except (TypeError, ValueError):
                raise ValueError(
                    f"GeometryConfig.altitude_m must be [z_min, z_max] in metres or None, got {self.altitude_m!r}"
                ) from None
            if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 <= lo <= hi):
                raise ValueError(f"GeometryConfig.altitude_m needs finite 0 <= z_min <= z_max, got {self.altitude_m!r}")
            object.__setattr__(self, "altitude_m", (lo, hi))
        if not (isinstance(self.timeslots, int) and self.timeslots >= 2):
            raise ValueError(f"GeometryConfig.timeslots must be an int >= 2, got {self.timeslots!r}")
        if not (self.timeslot_s > 0 and self.max_speed_mps > 0):
            raise ValueError(
                "GeometryConfig needs timeslot_s > 0 and max_speed_mps > 0, "
                f"got {self.timeslot_s!r}, {self.max_speed_mps!r}"
            )
        self.check_reachable()

    def check_reachable(self) -> None:
        """Raise ValueError, with the numbers, when the mission cannot be flown under the speed
        limit: some point of the start cell is farther from the target cell than one epoch's
        reach (``max_displacement_m``), or the corridor's shift (a multi-epoch mission's next
        target, for a UAV at the near edge of this one) is."""
        reach = self.max_displacement_m
        need, corner = 0.0, None
        s, t = self.start_cell, self.target_cell
        for x in (s.x_min, s.x_max):
            for y in (s.y_min, s.y_max):
                gx = max(0.0, t.x_min - x, x - t.x_max)
                gy = max(0.0, t.y_min - y, y - t.y_max)
                if math.hypot(gx, gy) > need:
                    need, corner = math.hypot(gx, gy), (x, y)
        tol = 1e-9 * max(1.0, reach)
        speeds = f"{self.timeslots - 1} timeslots of {self.timeslot_s} s at max_speed_mps = {self.max_speed_mps}"
        if need > reach + tol:
            raise ValueError(
                f"GeometryConfig: the mission cannot be flown: a UAV at {corner} in the start cell needs {need:.4g} m "
                f"to reach the target cell [{t.x_min:g}, {t.x_max:g}] x [{t.y_min:g}, {t.y_max:g}], but {speeds} "
                f"reach {reach:.4g} m; max_speed_mps must "
                f"be at least {need / ((self.timeslots - 1) * self.timeslot_s):.4g}"
            )
        if self.corridor_shift_m > reach + tol:
            raise ValueError(
                f"GeometryConfig: the mission cannot be flown: the corridor shifts by corridor_shift_m = "
                f"{self.corridor_shift_m} m per epoch, but {speeds} reach {reach:.4g} m; max_speed_mps must be at "
                f"least {self.corridor_shift_m / ((self.timeslots - 1) * self.timeslot_s):.4g}"
            )

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        for key in ("start_cell", "target_cell"):
            d[key] = dataclasses.asdict(d[key])
        d["jammer_x_range_m"] = list(self.jammer_x_range_m)
        if self.altitude_m is None:  # the plane: the paper's geometry, whose fingerprints name the shipped artefacts
            del d["altitude_m"]
        else:
            d["altitude_m"] = list(self.altitude_m)
        return d

    @classmethod
    def from_dict(cls, d) -> GeometryConfig:
        """The inverse of :meth:`to_dict` (cells as dicts or [x_min, x_max, y_min, y_max]); a
        GeometryConfig passes through. Unknown keys raise, naming them."""
        if isinstance(d, GeometryConfig):
            return d
        if not isinstance(d, dict):
            raise TypeError(f"a geometry configuration must be a GeometryConfig or a dict, got {type(d).__name__}")
        d = dict(d)
        check_keys(cls, d)
        for key in ("start_cell", "target_cell"):
            c = d.get(key)
            if isinstance(c, dict):
                d[key] = Cell(**c)
            elif isinstance(c, (list, tuple)):
                d[key] = Cell(*c)
        if "jammer_x_range_m" in d:
            d["jammer_x_range_m"] = tuple(d["jammer_x_range_m"])
        return cls(**d)

    def fingerprint(self) -> str:
        return fingerprint(self.to_dict())

    @property
    def dims(self) -> int:
        """2 (the plane) or 3 (with an altitude band): the last axis of every position."""
        return 2 if self.altitude_m is None else 3

    def bounds(self, cell: Cell) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(low, high) of a position in ``cell`` (and the altitude band in 3-D)."""
        if self.altitude_m is None:
            return cell.low, cell.high
        return (*cell.low, self.altitude_m[0]), (*cell.high, self.altitude_m[1])

    def for_swarm(self, n_uavs: int, reference_uavs: int = 4) -> GeometryConfig:
        """The geometry scaled for a swarm of ``n_uavs``: the cells, the corridor shift and the
        jammers' x range stretched by sqrt(n_uavs / reference_uavs) about the start cell's lower
        left corner, so the area per UAV stays that of the paper's 4 UAVs in 60 x 60 m (8 UAVs:
        85 x 85 m cells). Swarms of ``reference_uavs`` or fewer keep this geometry; the grid
        resolution, the jammers' y, the timeslots and the speed limit are kept."""
        if isinstance(n_uavs, bool) or not isinstance(n_uavs, int) or n_uavs < 2:
            raise ValueError(f"n_uavs must be an int >= 2, got {n_uavs!r}")
        k = max(1.0, math.sqrt(n_uavs / reference_uavs))
        if k == 1.0:
            return self
        ox, oy = self.start_cell.x_min, self.start_cell.y_min

        def scaled(c: Cell) -> Cell:
            return Cell(
                ox + k * (c.x_min - ox), ox + k * (c.x_max - ox), oy + k * (c.y_min - oy), oy + k * (c.y_max - oy)
            )

        lo, hi = self.jammer_x_range_m
        return dataclasses.replace(
            self,
            start_cell=scaled(self.start_cell),
            target_cell=scaled(self.target_cell),
            corridor_shift_m=k * self.corridor_shift_m,
            jammer_x_range_m=(ox + k * (lo - ox), ox + k * (hi - ox)),
        )

    @property
    def max_step_m(self) -> float:
        """Largest distance a UAV may cover in one timeslot (20 m/s x 2.23 s = 44.6 m)."""
        return self.max_speed_mps * self.timeslot_s

    @property
    def max_displacement_m(self) -> float:
        """Largest distance from start to final of a linearly blended epoch plan: ``max_step_m``
        over each of the ``timeslots - 1`` steps (223 m for the defaults)."""
        return self.max_step_m * (self.timeslots - 1)


# ----------------------------------------------------------------------------------------------
# timeslots and the speed limit


def interpolate(start: torch.Tensor, final: torch.Tensor, timeslots: int = 6) -> torch.Tensor:
    """Linear blend p_t = p_0 + (t / (T-1)) (p_final - p_0), t = 0..T-1: [..., N, 2] -> [..., T, N, 2]."""
    if start.shape[-1] not in (2, 3) or final.shape[-1] != start.shape[-1]:
        raise ValueError(
            f"start and final must have shape [..., N, 2] (or [..., N, 3] in 3-D), got "
            f"{tuple(start.shape)}, {tuple(final.shape)}"
        )
    if not (isinstance(timeslots, int) and timeslots >= 2):
        raise ValueError(f"timeslots must be an int >= 2, got {timeslots!r}")
    dtype = torch.promote_types(start.dtype, final.dtype)
    if not dtype.is_floating_point:
        dtype = torch.float32
    s = torch.linspace(0.0, 1.0, timeslots, dtype=dtype, device=start.device).view(timeslots, 1, 1)
    start, final = start.to(dtype).unsqueeze(-3), final.to(dtype).unsqueeze(-3)
    # not addcmul: its fused multiply-add rounds differently, and plans whose UAVs meet at one
    # timeslot (d -> d0, bearing undefined) would score differently from earlier releases
    return start + s * (final - start)


def step_lengths(trajectory: torch.Tensor) -> torch.Tensor:
    """Distance each UAV moves in each timeslot: [..., T, N, 2] -> [..., T-1, N]."""
    return torch.linalg.vector_norm(trajectory[..., 1:, :, :] - trajectory[..., :-1, :, :], dim=-1)


#: relative tolerance of the speed check: a step longer than max_step_m * (1 + SPEED_RTOL)
#: breaks the limit (the rounding of a step pulled to exactly the limit does not)
SPEED_RTOL = 1e-6


def within_reach(
    start: torch.Tensor, final: torch.Tensor, max_displacement_m: float, low=None, high=None, rounds: int = 8
) -> torch.Tensor:
    """Finals [..., N, D] a linear blend from ``start`` (broadcasting) can reach under the speed
    limit: a final farther than ``max_displacement_m`` from its start is moved into the disc of
    that radius about the start and, with ``low``/``high`` (the target cell's bounds, [D]
    tensors or sequences), into the cell too (alternating projections onto the two convex sets,
    the cell first, ending on the disc); every other final is returned bit for bit."""
    disp = final - start
    length = torch.linalg.vector_norm(disp, dim=-1, keepdim=True)
    far = length > max_displacement_m
    if not bool(far.any()):
        return final

    def pull(p):
        d = p - start
        n = torch.linalg.vector_norm(d, dim=-1, keepdim=True)
        return torch.where(n > max_displacement_m, start + d * (max_displacement_m / n.clamp_min(1e-30)), p)

    p = final
    if low is None:
        p = pull(p)
    else:
        lo = torch.as_tensor(low, dtype=final.dtype, device=final.device)
        hi = torch.as_tensor(high, dtype=final.dtype, device=final.device)
        for _ in range(rounds):
            p = pull(torch.maximum(torch.minimum(p, hi), lo))
    return torch.where(far, p, final)


def speed_violations(trajectory: torch.Tensor, max_step_m: float) -> torch.Tensor:
    """bool [...] of trajectories [..., T, N, D]: some UAV moves more than ``max_step_m`` in one
    timeslot (beyond the relative tolerance ``SPEED_RTOL``)."""
    return (step_lengths(trajectory) > max_step_m * (1.0 + SPEED_RTOL)).flatten(-2).any(dim=-1)


def speed_excess(trajectory: torch.Tensor, max_step_m: float) -> torch.Tensor:
    """Metres [...] of trajectories [..., T, N, D]: the summed excess of every step over ``max_step_m``."""
    return (step_lengths(trajectory) - max_step_m).clamp_min(0.0).flatten(-2).sum(dim=-1)


def keep_formation(starts: torch.Tensor, cell: Cell, shift_m: float, altitude_m=None) -> torch.Tensor:
    """The formation-keeping plan: the starts translated by ``shift_m`` along +x, clipped into
    ``cell`` (with the released cells no clipping happens, and every start distance is kept).
    In 3-D (starts [..., N, 3]) the altitudes stay, clipped into ``altitude_m`` when given."""
    if starts.shape[-1] == 3:
        xy = cell.clip(starts[..., :2] + torch.tensor([shift_m, 0.0], dtype=starts.dtype, device=starts.device))
        z = starts[..., 2:] if altitude_m is None else starts[..., 2:].clamp(*altitude_m)
        return torch.cat([xy, z], -1)
    return cell.clip(starts + torch.tensor([shift_m, 0.0], dtype=starts.dtype, device=starts.device))


def limit_steps(trajectory: torch.Tensor, max_step_m: float) -> torch.Tensor:
    """Clip every step of a trajectory [..., T, N, 2] to at most ``max_step_m``, in order.

    Timeslot t is moved toward t-1 (already clipped) along the planned step, so the result
    respects the speed limit and keeps each planned direction of travel; t = 0 is kept.
    """
    out = [trajectory[..., 0, :, :]]
    for t in range(1, trajectory.shape[-3]):
        step = trajectory[..., t, :, :] - out[-1]
        length = torch.linalg.vector_norm(step, dim=-1, keepdim=True)
        scale = torch.clamp_max(max_step_m / length.clamp_min(1e-30), 1.0)
        out.append(out[-1] + step * scale)
    return torch.stack(out, dim=-3)


# ----------------------------------------------------------------------------------------------
# rotation (Adaptive Movement Model)


def _align(t: torch.Tensor, points: torch.Tensor, batch_ndim: int) -> torch.Tensor:
    """View t [*batch, *rest] with singleton dims inserted so it broadcasts against points' event dims."""
    extra = points.dim() - 1 - batch_ndim
    if extra < 0:
        raise ValueError(f"points of shape {tuple(points.shape)} have fewer dims than the frame's batch {batch_ndim}")
    return t.reshape(*t.shape[:batch_ndim], *([1] * extra), *t.shape[batch_ndim:])


def rotate(points: torch.Tensor, angle_deg, center) -> torch.Tensor:
    """Rotate points [..., 2] counter-clockwise by angle_deg about center (both broadcast)."""
    points = torch.as_tensor(points)
    a = torch.deg2rad(torch.as_tensor(angle_deg, dtype=points.dtype, device=points.device))
    c = torch.as_tensor(center, dtype=points.dtype, device=points.device)
    cos, sin = torch.cos(a).unsqueeze(-1), torch.sin(a).unsqueeze(-1)
    rel = points - c
    rx, ry = rel[..., :1], rel[..., 1:]
    return c + torch.cat([cos * rx - sin * ry, sin * rx + cos * ry], dim=-1)


@dataclass
class AdaptiveFrame:
    """The corridor frame of the Adaptive Movement Model.

    ``center`` [..., 2] is the swarm's centre of mass at the start and ``angle_deg`` [...] the
    direction of the target seen from it. ``to_frame`` rotates by -angle about the centre (the
    target then lies along +x), ``from_frame`` rotates back. Points passed to either have the
    frame's batch dims first, then any event dims, then xy (e.g. [..., N, 2] or [..., T, N, 2]).
    """

    center: torch.Tensor
    angle_deg: torch.Tensor

    @classmethod
    def from_target(cls, starts: torch.Tensor, target: torch.Tensor) -> AdaptiveFrame:
        """starts [..., N, 2], target [..., 2]."""
        starts = torch.as_tensor(starts)
        if starts.dim() < 2 or starts.shape[-1] != 2:
            raise ValueError(f"starts must have shape [..., N, 2], got {tuple(starts.shape)}")
        target = torch.as_tensor(target, dtype=starts.dtype, device=starts.device)
        center = starts.mean(dim=-2)
        center, target = torch.broadcast_tensors(center, target)
        d = target - center
        if bool((torch.linalg.vector_norm(d, dim=-1) == 0).any()):
            raise ValueError("target coincides with the swarm's centre of mass: the direction is undefined")
        angle = torch.rad2deg(torch.atan2(d[..., 1], d[..., 0]))
        return cls(center=center, angle_deg=angle)

    def to_frame(self, points: torch.Tensor) -> torch.Tensor:
        nb = self.angle_deg.dim()
        return rotate(points, _align(-self.angle_deg, points, nb), _align(self.center, points, nb))

    def from_frame(self, points: torch.Tensor) -> torch.Tensor:
        nb = self.angle_deg.dim()
        return rotate(points, _align(self.angle_deg, points, nb), _align(self.center, points, nb))


# ----------------------------------------------------------------------------------------------
# collisions


def pairwise_distances(points: torch.Tensor) -> torch.Tensor:
    """[..., N, 2] -> [..., N, N] Euclidean distances."""
    d = points.unsqueeze(-2) - points.unsqueeze(-3)
    return torch.linalg.vector_norm(d, dim=-1)


# Collision checks work on the P = N(N-1)/2 unordered pairs with x and y as separate contiguous
# tensors [..., T, N]: broadcasting over a trailing xy axis of size 2 is several times slower.


def _pair_index(n: int, device) -> tuple[torch.Tensor, torch.Tensor]:
    a, b = torch.triu_indices(n, n, offset=1, device=device)
    return a, b


def _pair_diff_xy(points: torch.Tensor) -> tuple[torch.Tensor, ...]:
    """Pair differences of points [..., N, D] as (dx, dy[, dz]) [..., P] (pair p = (a, b), a < b,
    in the order of :func:`_pair_index`: point b minus point a).

    One subtraction per pair and coordinate on the strided column views, then one stack: much
    faster than a batched matmul with the [N, P] incidence matrix (tiny GEMMs) or a gather.
    """
    pairs = pair_list(points.shape[-2])
    out = []
    for c in range(points.shape[-1]):
        x = points[..., c]
        out.append(torch.stack([x[..., j] - x[..., i] for i, j in pairs], -1))
    return tuple(out)


def _sq(d: tuple) -> torch.Tensor:
    """Squared norm of a tuple of coordinate tensors: dx * dx + dy * dy (+ dz * dz)."""
    out = d[0] * d[0]
    for c in d[1:]:
        out = out + c * c
    return out


def _sq_fused(d: tuple) -> torch.Tensor:
    """The same with fused multiply-adds (the closest approach's arithmetic, as it always was)."""
    out = d[0] * d[0]
    for c in d[1:]:
        out = out.addcmul_(c, c)
    return out


def _closest_sq(r0: tuple, r1: tuple) -> torch.Tensor:
    """Squared minimum distance along r(s) = r0 + s (r1 - r0), s in [0, 1] (elementwise; r0 and
    r1 tuples of coordinate tensors).

    s* = clamp(-r0.v / v.v, 0, 1); where v = 0 the numerator is 0 too, so s* = 0.
    """
    v = tuple(b - a for a, b in zip(r0, r1))
    vv = _sq_fused(v).clamp_min_(1e-30)
    num = r0[0] * v[0]
    for a, b in zip(r0[1:], v[1:]):
        num = num.addcmul_(a, b)
    s = num.neg_().div_(vv).clamp_(0.0, 1.0)
    return _sq_fused(tuple(vc.mul_(s).add_(a) for a, vc in zip(r0, v)))


def closest_approach(p0: torch.Tensor, p1: torch.Tensor) -> torch.Tensor:
    """Minimum distance of every UAV pair while all move linearly from p0 to p1: [..., N, N].

    The relative position r(s) = r0 + s v, s in [0, 1], is closest at s* = clamp(-r0.v / v.v, 0, 1).
    """
    n = p0.shape[-2]
    a, b = _pair_index(n, p0.device)
    d2 = _closest_sq(_pair_diff_xy(p0), _pair_diff_xy(p1))
    return _pairs_to_matrix(torch.sqrt(d2), n, a, b, 0.0)


def _pairs_to_matrix(rows: torch.Tensor, n: int, a, b, diag) -> torch.Tensor:
    out = torch.full((*rows.shape[:-1], n * n), diag, dtype=rows.dtype, device=rows.device)
    out.index_copy_(-1, a * n + b, rows)
    out.index_copy_(-1, b * n + a, rows)
    return out.view(*rows.shape[:-1], n, n)


@dataclass
class CollisionReport:
    """violated [...] bool (some pair closer than the minimum separation under the rule, less the
    rounding tolerance: ``min_separation`` here is that limit), and
    per pair, in the rule's scope: ``pair_rows`` [..., P] the smallest distance of each unordered
    pair (a < b, in ``torch.triu_indices`` order; +inf for rule 1, which has no scope). The
    matrices ``pairs`` [..., N, N] (bool, symmetric: the offending pairs) and ``pair_distance``
    [..., N, N] (+inf on the diagonal) are built on access; min_distance [...] is the minimum."""

    rule: int
    continuous: bool
    violated: torch.Tensor
    pair_rows: torch.Tensor
    min_distance: torch.Tensor
    min_separation: float
    n_uavs: int

    @property
    def pair_distance(self) -> torch.Tensor:
        a, b = _pair_index(self.n_uavs, self.pair_rows.device)
        return _pairs_to_matrix(self.pair_rows, self.n_uavs, a, b, math.inf)

    @property
    def pairs(self) -> torch.Tensor:
        return self.pair_distance < self.min_separation

    def shortfall(self) -> torch.Tensor:
        """Sum over pairs of how far each falls short of the minimum separation (m) [...]."""
        return torch.clamp_min(self.min_separation - self.pair_rows, 0.0).sum(dim=-1)

    def rate(self) -> float:
        """Share of samples with at least one violating pair."""
        return float(self.violated.float().mean()) if self.violated.numel() else 0.0

    def pair_list(self, index=()) -> list[tuple[int, int]]:
        """Offending pairs (i < j) of one sample, e.g. ``report.pair_list((3,))``."""
        m = self.pairs[index]
        if m.dim() != 2:
            raise ValueError(
                f"index {index!r} must select one sample; pairs has batch shape {tuple(self.pairs.shape[:-2])}"
            )
        return [(int(i), int(j)) for i, j in torch.triu(m, diagonal=1).nonzero().tolist()]


def check_rule(rule) -> int:
    """Validate a collision rule (1, 2 or 3) and return it; raises ValueError naming the value."""
    if isinstance(rule, bool) or not isinstance(rule, int) or rule not in RULES:
        raise ValueError(f"collision rule must be 1, 2 or 3, got {rule!r}")
    return rule


def check_collisions(
    trajectory: torch.Tensor,
    rule: int,
    min_separation: float = DEFAULT_MIN_SEPARATION_M,
    *,
    continuous: bool = True,
    rtol: float = 1e-6,
    validate: bool = True,
) -> CollisionReport:
    """Check a trajectory [..., T, N, 2] against a collision rule.

    Rule 1: no constraint. Rule 2: the final positions (last timeslot) pairwise >= min_separation.
    Rule 3: no two UAVs closer than min_separation at any time: with ``continuous=True`` (the
    default) the closest approach of linearly moving UAVs between consecutive timeslots, with
    ``continuous=False`` only the timeslots themselves (as the released code sampled). A
    multi-epoch trajectory [..., E, T, N, 2] gives a report per epoch.

    A pair exactly ``min_separation`` apart is allowed. Interpolated positions carry rounding
    (float32: about 1e-5 m at 100 m), so a pair is a violation only when it is closer than
    ``min_separation * (1 - rtol)`` (20 um for the defaults): a formation translated at a
    constant 20 m does not collide with itself through rounding.

    NaN or infinite positions, and positions too large for their dtype's resolution, raise
    (``validate=False`` skips that scan, for callers that checked already).
    """
    rule = check_rule(rule)
    traj = torch.as_tensor(trajectory)
    if traj.dim() < 3 or traj.shape[-1] not in (2, 3):
        raise ValueError(
            f"trajectory must have shape [..., T, N, 2] (or [..., T, N, 3] in 3-D), got {tuple(traj.shape)}"
        )
    if not traj.is_floating_point():
        traj = traj.to(torch.float32)
    if validate:
        check_coordinates(traj, "trajectory")
    if not (math.isfinite(min_separation) and min_separation >= 0):
        raise ValueError(f"min_separation must be a finite number >= 0, got {min_separation!r}")
    n = traj.shape[-2]
    if traj.shape[-3] < 1 or n < 2:
        raise ValueError(
            f"trajectory [..., T, N, D] needs T >= 1 timeslots and N >= 2 UAVs (pairs to check), got "
            f"T = {traj.shape[-3]}, N = {n} (shape {tuple(traj.shape)})"
        )
    batch = traj.shape[:-3]
    a, b = _pair_index(n, traj.device)
    if rule == 1:
        rows = torch.full((*batch, a.numel()), math.inf, dtype=traj.dtype, device=traj.device)
        return CollisionReport(
            1,
            continuous,
            torch.zeros(batch, dtype=torch.bool, device=traj.device),
            rows,
            rows[..., 0] if a.numel() else torch.full(batch, math.inf),
            min_separation,
            n,
        )
    # pair differences in float64: a planner that converges onto the 20 m boundary must not be
    # judged by float32 rounding of the differences (about 1e-5 m at 100 m, the size of rtol)
    out_dtype = traj.dtype
    exact = traj.double() if traj.device.type == "cpu" or traj.dtype == torch.float64 else traj
    if rule == 2:
        d2 = _sq(_pair_diff_xy(exact[..., -1, :, :]))
    else:
        d = _pair_diff_xy(exact)  # [..., T, P] per coordinate
        if continuous and traj.shape[-3] >= 2:
            d2 = _closest_sq(tuple(c[..., :-1, :] for c in d), tuple(c[..., 1:, :] for c in d)).amin(dim=-2)
        else:
            d2 = _sq(d).amin(dim=-2)
    limit = min_separation * (1.0 - rtol)
    violated = (d2 < limit * limit).any(dim=-1)
    rows = torch.sqrt(d2).to(out_dtype)
    return CollisionReport(rule, continuous, violated, rows, rows.amin(dim=-1), limit, n)


def _pair_sum(push: torch.Tensor, a, b, n: int) -> torch.Tensor:
    """Per point [..., N], the sum of the pairs' pushes [..., P]: +push at b, -push at a."""
    out = push.new_zeros((*push.shape[:-1], n))
    return out.index_add_(-1, b, push).index_add_(-1, a, -push)


def _push_apart(f, a, b, sep: float, box, iterations: int, coincident: torch.Tensor, starts=None, min_tau: float = 0.1):
    """Push apart every pair of finals [..., N, D] (pairs ``a`` < ``b``) that falls short of
    ``sep``, half the shortfall each, clipped to ``box`` ((low, high) per coordinate: the cell,
    and in 3-D the altitude band), until none does (at most ``iterations`` rounds).

    Without ``starts``: at the finals, along the pair's axis (``coincident`` [P, 2]: the
    horizontal split direction of UAVs on one point). With ``starts`` (rule 3): at the closest
    approach of the pair's straight paths, r(tau) = r0 + tau (r1 - r0): the finals move apart
    along r(tau*) so that r(tau*) grows by the shortfall (a move of the finals by d moves the
    pair at tau* by tau* d; tau* floored at ``min_tau``, which bounds the move); an exact
    crossing (r(tau*) = 0) moves them apart across the relative motion, horizontally (a purely
    vertical relative motion: along the split direction)."""
    # coordinate by coordinate: the pair differences as products with the [N, P] incidence matrix
    # (+1 at b, -1 at a: exact), the moves summed by index_add in a fixed order (the same plan is
    # repaired bit for bit alike in any batch): 2-4x the speed of gathers over [..., N, 2] (the
    # planners repair every candidate they score)
    n, p, d = f.shape[-2], a.numel(), f.shape[-1]
    m = torch.zeros(n, p, dtype=f.dtype, device=f.device)
    m[b, torch.arange(p, device=f.device)] = 1.0
    m[a, torch.arange(p, device=f.device)] = -1.0
    xs = [f[..., c].contiguous() for c in range(d)]
    if starts is not None:
        r0 = [starts[..., c] @ m for c in range(d)]
    split = [coincident[:, 0].to(f.dtype), coincident[:, 1].to(f.dtype)] + [
        torch.zeros_like(coincident[:, 0], dtype=f.dtype)
    ] * (d - 2)
    for _ in range(iterations):
        r = [x @ m for x in xs]
        if starts is not None:  # the pair where its paths come closest
            v = [rc - r0c for rc, r0c in zip(r, r0)]
            vv = _sq(v)
            tau = (-sum(r0c * vc for r0c, vc in zip(r0, v)) / vv.clamp_min(1e-12)).clamp(0.0, 1.0)
            r = [r0c + tau * vc for r0c, vc in zip(r0, v)]
        dist = torch.linalg.vector_norm(torch.stack(r, -1), dim=-1)  # (bit for bit the earlier repair's)
        short = torch.clamp_min(sep - dist, 0.0)
        if not bool((short > 0).any()):
            break
        far = dist > 1e-9
        dc = dist.clamp_min(1e-9)
        if starts is None:
            k = 0.5 * short
            across = split
        else:
            k = 0.5 * short / tau.clamp_min(min_tau)
            vh = (v[0] * v[0] + v[1] * v[1]) if d == 3 else vv
            vn = vh.sqrt().clamp_min(1e-12)
            across = [-v[1] / vn, v[0] / vn] + [torch.zeros_like(vn)] * (d - 2)
            if d == 3:  # a vertical relative motion: across it along the split direction
                flat = vh <= 1e-18
                across = [torch.where(flat, sc, ac) for sc, ac in zip(split, across)]
        xs = [
            (x + _pair_sum(torch.where(far, rc / dc, ac) * k, a, b, n)).clamp(lo, hi)
            for x, rc, ac, lo, hi in zip(xs, r, across, box[0], box[1])
        ]
    return torch.stack(xs, -1)


def repair_finals(
    starts: torch.Tensor,
    finals: torch.Tensor,
    rule: int,
    cell: Cell,
    min_separation: float = DEFAULT_MIN_SEPARATION_M,
    *,
    timeslots: int = 6,
    continuous: bool = True,
    iterations: int = 60,
    margin: float = 1e-3,
    blend_steps: int = 20,
    corridor_shift: float | None = None,
    altitude_m: tuple | None = None,
) -> torch.Tensor:
    """Move planned finals [..., N, 2] (in 3-D [..., N, 3], with ``altitude_m`` = (z_min,
    z_max)) apart so the plan satisfies the rule, staying in ``cell`` (and the altitude band).

    1. Push apart (rules 2 and 3): every pair closer than the minimum separation is pushed
       apart along its axis by its shortfall (half each), the result clipped to the cell;
       repeated until no pair is short (at most ``iterations`` rounds). Coincident UAVs are
       split along a fixed horizontal direction per pair.
    2. Rule 3: push apart along the paths (:func:`_push_apart`): every pair whose straight
       paths come closer than the minimum separation is pushed apart at its closest approach,
       the result clipped to the cell (at most ``iterations`` rounds).
    3. Fall back (whatever still violates the rule, e.g. paths that cross near the starts): blend the
       finals toward the formation-keeping plan (the starts translated into the cell along +x),
       f = l * finals + (1 - l) * kept (kept = starts + (corridor_shift, 0), by default one cell
       width: the start cell is the cell before ``cell``; in 3-D at the starts' altitudes), with
       the largest l in a grid of ``blend_steps`` + 1 values whose plan satisfies the rule. kept
       keeps every start distance, so when the starts are themselves separated a plan that
       satisfies rules 2 and 3 always exists (l = 0).
       ``blend_steps=0``: no fallback; the pushed finals are returned as they are (they may still
       violate the rule): the planners' cheap repair, whose result the rule check then judges.

    Batched over the leading dims; rule 1 returns the finals unchanged (clipped to the cell).
    """
    rule = check_rule(rule)
    for name, v in (("iterations", iterations), ("blend_steps", blend_steps)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise ValueError(f"repair_finals: {name} must be an int >= 0, got {v!r}")
    dims = finals.shape[-1]
    if dims not in (2, 3) or (dims == 3) != (altitude_m is not None):
        raise ValueError(
            f"repair_finals: finals [..., N, 2] in the plane, or [..., N, 3] with altitude_m=(z_min, "
            f"z_max); got shape {tuple(finals.shape)} and altitude_m={altitude_m!r}"
        )
    box = ([cell.x_min, cell.y_min], [cell.x_max, cell.y_max])
    if dims == 3:
        box = (box[0] + [float(altitude_m[0])], box[1] + [float(altitude_m[1])])
    lo, hi = (torch.tensor(c, dtype=finals.dtype, device=finals.device) for c in box)
    f = torch.maximum(torch.minimum(finals, hi), lo)  # cell.clip, and the altitude band
    if rule == 1:
        return f
    n = f.shape[-2]
    a, b = _pair_index(n, f.device)
    sep = min_separation * (1.0 + margin)
    # a fixed split direction per pair, for coincident UAVs
    ang = torch.arange(a.numel(), dtype=f.dtype, device=f.device) * 2.399963  # golden angle
    split = torch.stack([torch.cos(ang), torch.sin(ang)], -1)
    f = _push_apart(f, a, b, sep, box, iterations, split)  # 1. at the finals
    if rule == 3:  # 2. at the closest approach of each pair's straight paths
        f = _push_apart(f, a, b, sep, box, iterations, split, starts=starts.to(f.dtype))
    if blend_steps == 0:
        return f

    def ok(cand):  # [..., K, N, D] -> [..., K]
        traj = interpolate(starts.unsqueeze(-3).to(cand.dtype), cand, timeslots)
        return ~check_collisions(traj, rule, min_separation, continuous=continuous).violated

    if bool(ok(f.unsqueeze(-3)).all()):
        return f
    kept = keep_formation(
        starts.to(f.dtype), cell, cell.x_max - cell.x_min if corridor_shift is None else corridor_shift, altitude_m
    )
    lam = torch.linspace(1.0, 0.0, blend_steps + 1, dtype=f.dtype, device=f.device).view(-1, 1, 1)
    cands = lam * f.unsqueeze(-3) + (1.0 - lam) * kept.unsqueeze(-3)  # [..., K, N, D]
    good = ok(cands)
    first = torch.where(
        good.any(-1), good.to(torch.int64).argmax(-1), torch.full_like(good[..., 0], blend_steps, dtype=torch.int64)
    )
    return cands.gather(-3, first[..., None, None, None].expand(*first.shape, 1, n, dims)).squeeze(-3)
