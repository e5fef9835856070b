"""uavswarm.physics.geometry.cells: the start and target cells, their grids and samplers, and the
scene's geometry (:class:`GeometryConfig`: cells, corridor, timeslots, the speed limit, 3-D band)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import torch

from uavswarm._checks import check_keys
from uavswarm._fingerprint import fingerprint
from uavswarm.physics.radio import RadioConfig

RULES = (1, 2, 3)
#: the minimum UAV separation lives in RadioConfig (MODEL.md section 1); this is its default
DEFAULT_MIN_SEPARATION_M: float = RadioConfig.__dataclass_fields__["min_separation_m"].default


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


def sample_sequential_box(
    k: int,
    n: int,
    low,
    high,
    min_separation: float,
    *,
    generator: torch.Generator | None = None,
    dtype=torch.float32,
    device=None,
    tries: int = 64,
    rounds: int = 200,
    where: str | None = None,
) -> torch.Tensor:
    """k formations of n points in the box [low, high], every pair >= min_separation apart, by random
    sequential addition: point j is uniform over the box less the disks (balls, in 3-D) of the points
    before it, drawn by rejection per formation (``tries`` candidates a round, at most ``rounds``
    rounds). Each point is uniform given the earlier ones, so the formation is not uniform over the
    feasible set (as :func:`sample_separated_box`'s is), but dense swarms that joint rejection cannot
    place (16 UAVs 20 m apart in a 120 x 120 m cell) are drawn in milliseconds. [k, n, D]."""
    if not (isinstance(k, int) and k >= 0 and isinstance(n, int) and n >= 1):
        raise ValueError(f"sample_sequential needs ints k >= 0 and n >= 1, got k={k!r}, n={n!r}")
    dims = len(low)
    lo = torch.tensor(low, dtype=dtype, device=device)
    span = torch.tensor(high, dtype=dtype, device=device) - lo
    out = torch.empty(k, n, dims, dtype=dtype, device=lo.device)
    s2 = float(min_separation) ** 2
    for j in range(n):
        todo = torch.arange(k, device=lo.device)
        for _ in range(rounds):
            if todo.numel() == 0:
                break
            cand = lo + torch.rand(todo.numel(), tries, dims, generator=generator, dtype=dtype, device=lo.device) * span
            if j:
                d2 = ((cand.unsqueeze(2) - out[todo, :j].unsqueeze(1)) ** 2).sum(-1)  # [m, tries, j]
                ok = (d2 >= s2).all(-1)
            else:
                ok = torch.ones(cand.shape[:2], dtype=torch.bool, device=lo.device)
            found = ok.any(-1)
            first = ok.to(torch.int8).argmax(-1)
            hit = todo[found]
            out[hit, j] = cand[found, first[found]]
            todo = todo[~found]
        if todo.numel():
            raise ValueError(
                f"could not place {n} points {min_separation} m apart in {where or (tuple(low), tuple(high))}: point "
                f"{j + 1} found no room in {rounds * tries} tries"
            )
    return out


#: how formations of separated starts are drawn: name -> sampler(k, n, low, high, min_separation, ...)
START_SAMPLERS = {"uniform": sample_separated_box, "sequential": sample_sequential_box}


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
