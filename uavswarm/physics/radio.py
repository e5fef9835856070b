"""uavswarm.physics.radio: the one batched radio kernel that every algorithm scores with.

``link_metrics(positions, nulls_deg, jammer, cfg)`` takes UAV positions ``[..., N, 2]`` (m),
antenna null directions ``[..., N]`` (degrees) and the jammer ``[..., 2]`` (or ``[..., J, 2]``
with ``multi_jammer=True``); the leading dimensions broadcast against each other. It returns
per-link Shannon capacities ``[..., N, N]``, the mask of counted links, C_avg, C_min and the
fitness F = C_avg^alpha * C_min^beta, exactly as ``shared/MODEL.md`` section 1 specifies.

Internally the batch is flattened and moved to the last, contiguous axis (``[N, N, B]``) and
processed in chunks that stay in cache; that layout is what makes the elementwise work
vectorise (see ``benchmarks/kernel.py``). Nothing loops over samples, links or scenarios.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from typing import Literal

import torch

from uavswarm._checks import check_keys
from uavswarm._fingerprint import fingerprint
from uavswarm.physics.antenna import (
    AntennaPattern,
    ArrayAntenna,
    NullSteeringPattern,
    OmniPattern,
    TablePattern,
    pattern_from_dict,
    pattern_to_dict,
    wrapped_angle_deg,
)

__all__ = [
    "RadioConfig",
    "LinkMetrics",
    "EpochMetrics",
    "link_metrics",
    "epoch_fitness",
    "nulls_toward",
    "draw_shadowing",
    "LINK_MODES",
    "NULL_POLICIES",
    "nulls_at_strongest",
    "set_compile",
    "compile_enabled",
]

LINK_MODES = ("routed", "all")
#: computed nulls: ``"jammer"`` (the one jammer) or ``"strongest"`` (per UAV, the jammer it receives
#: most strongly before its own antenna: path loss, jammer antenna gain, shadowing; the same as
#: ``"jammer"`` with one jammer)
NULL_POLICIES = ("jammer", "strongest")
_LN2 = math.log(2.0)
_RAD2DEG = 180.0 / math.pi


@dataclass(frozen=True)
class RadioConfig:
    """Every constant of the radio model (MODEL.md section 1), plus the switches of ``released``.

    Use ``RadioConfig.preset("standard")`` (the paper's equations) or
    ``RadioConfig.preset("released")`` (the authors' notebooks, quirks included), and
    ``dataclasses.replace(cfg, ...)`` (or ``cfg.replace(...)``) to change a value.
    """

    wavelength_m: float = 0.125
    bandwidth_hz: float = 20e6
    uav_power_dbm: float = 20.0
    jammer_power_dbm: float = 100.0
    noise_dbm: float = -100.0
    d0_m: float = 1.0
    #: distances are clamped to at least this before the path loss; None: d0_m (``standard``, as
    #: MODEL.md writes L(d)); ``released`` takes the true distance with a 1e-6 m floor so that d = 0
    #: stays finite (MODEL.md 1(d): the released code takes log10 of the unclamped distance)
    distance_floor_m: float | None = None
    pl_d0_db: float = 30.0
    pl_exponent: float = 2.7
    min_separation_m: float = 20.0
    n_uavs: int = 4
    alpha: float = 1.0
    beta: float = 1.0
    shadowing_sigma_db: float = 0.0
    uav_antenna: AntennaPattern = field(default_factory=NullSteeringPattern)
    jammer_antenna: AntennaPattern = field(default_factory=TablePattern)
    # --- the switches of the released code (all off in ``standard``; quirk (d) is distance_floor_m) ----
    #: (a) add the released Friis term: P + G_tx + G_rx - friis_db - 20 log10(lambda / d) - L(d)
    released_friis: bool = False
    friis_db: float = 21.98
    #: (b) interference used for link i->j: "receiver" (j, physical) or "transmitter" (i, released)
    interference_at: Literal["receiver", "transmitter"] = "receiver"
    #: (c) truncate each UAV's interference in dBm toward zero to an integer before use
    truncate_interference: bool = False
    name: str = "custom"

    def __post_init__(self) -> None:
        positive = ("wavelength_m", "bandwidth_hz", "d0_m", "pl_exponent")
        for key in positive:
            value = getattr(self, key)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"RadioConfig.{key} must be a finite number > 0, got {value!r}")
        for key in ("uav_power_dbm", "jammer_power_dbm", "noise_dbm", "pl_d0_db", "alpha", "beta", "friis_db"):
            value = getattr(self, key)
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ValueError(f"RadioConfig.{key} must be a finite number, got {value!r}")
        if self.distance_floor_m is not None and not (
            isinstance(self.distance_floor_m, (int, float))
            and math.isfinite(self.distance_floor_m)
            and self.distance_floor_m > 0
        ):
            raise ValueError(
                f"RadioConfig.distance_floor_m must be a finite number > 0 or None, got {self.distance_floor_m!r}"
            )
        if not (math.isfinite(self.shadowing_sigma_db) and self.shadowing_sigma_db >= 0):
            raise ValueError(f"RadioConfig.shadowing_sigma_db must be >= 0, got {self.shadowing_sigma_db!r}")
        if self.min_separation_m < 0:
            raise ValueError(f"RadioConfig.min_separation_m must be >= 0, got {self.min_separation_m!r}")
        if not (isinstance(self.n_uavs, int) and self.n_uavs >= 2):
            raise ValueError(f"RadioConfig.n_uavs must be an int >= 2, got {self.n_uavs!r}")
        if self.interference_at not in ("receiver", "transmitter"):
            raise ValueError(
                f"RadioConfig.interference_at must be 'receiver' or 'transmitter', got {self.interference_at!r}"
            )
        for key in ("uav_antenna", "jammer_antenna"):
            if not callable(getattr(getattr(self, key), "gain_db", None)):
                raise TypeError(f"RadioConfig.{key} must have a gain_db(delta_deg) method, got {getattr(self, key)!r}")

    PRESETS = ("standard", "released")

    @classmethod
    def preset(cls, name: str, **overrides) -> RadioConfig:
        """``standard``: the paper's link budget with the directional jammer.

        ``released``: the authors' code: isotropic 0 dB jammer, (a) the released Friis term,
        (b) interference taken at the transmitter, (c) interference truncated to integer dBm,
        (d) no clamp of the distance at d0 (a 1e-6 m floor keeps d = 0 finite).
        """
        if name == "standard":
            base = cls(name="standard")
        elif name == "released":
            base = cls(
                name="released",
                jammer_antenna=OmniPattern(0.0),
                released_friis=True,
                interference_at="transmitter",
                truncate_interference=True,
                distance_floor_m=1e-6,
            )
        else:
            raise ValueError(f"unknown radio preset {name!r}; expected one of {list(cls.PRESETS)}")
        return dataclasses.replace(base, **overrides) if overrides else base

    def replace(self, **changes) -> RadioConfig:
        return dataclasses.replace(self, **changes)

    # derived constants, in one place
    def noise_mw(self) -> float:
        return 10.0 ** (self.noise_dbm / 10.0)

    def floor_m(self) -> float:
        """The distance below which the path loss is held constant."""
        return self.d0_m if self.distance_floor_m is None else self.distance_floor_m

    # serialisation: every artefact stores the configuration that made it
    def to_dict(self) -> dict:
        """A JSON-able dict of every field (antennas as ``{"pattern": name, ...}``); the inverse
        of :meth:`from_dict`."""
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        d["uav_antenna"], d["jammer_antenna"] = pattern_to_dict(self.uav_antenna), pattern_to_dict(self.jammer_antenna)
        return d

    @classmethod
    def from_dict(cls, d) -> RadioConfig:
        """A RadioConfig from :meth:`to_dict`'s output, or a preset name (the shorthand)."""
        if isinstance(d, RadioConfig):
            return d
        if isinstance(d, str):
            return cls.preset(d)
        if not isinstance(d, dict):
            raise TypeError(
                f"a radio configuration must be a RadioConfig, a preset name or a dict, got {type(d).__name__}"
            )
        d = dict(d)
        check_keys(cls, d)
        for key in ("uav_antenna", "jammer_antenna"):
            if isinstance(d.get(key), dict):
                d[key] = pattern_from_dict(d[key])
        return cls(**d)

    def fingerprint(self) -> str:
        """A short hash of every field: equal configurations, equal fingerprints."""
        return fingerprint(self.to_dict())

    def describe(self) -> str:
        """``name`` plus the fields that differ from that preset (for messages)."""
        base = RadioConfig.preset(self.name) if self.name in self.PRESETS else RadioConfig()
        diff = [f"{k}={v}" for k, v in self.to_dict().items() if base.to_dict()[k] != v and k != "name"]
        return f"radio={self.name}" + (f" ({', '.join(diff)})" if diff else "") + f" [fingerprint {self.fingerprint()}]"


class LinkMetrics:
    """Result of :func:`link_metrics`; every field has the broadcast batch shape ``[...]`` first.

    ``c_avg``, ``c_min``, ``fitness`` [...]: tensors. ``capacity`` [..., N, N] bit/s
    (``capacity[..., i, j]`` is link i -> j, zero on the diagonal), ``used`` [..., N, N] bool
    (the links counted in C_avg and C_min) and ``interference_dbm`` [..., N] (the jammer power
    each UAV receives, after the released truncation when that quirk is on) are assembled on
    first access, so a caller that only needs the fitness (the GA) never pays for them.
    """

    def __init__(self, cap_rows, used_rows, interf, c_avg, c_min, fitness, batch: torch.Size, n: int):
        self._cap_rows, self._used_rows, self._interf = cap_rows, used_rows, interf
        self._batch, self._n = tuple(batch), n
        self.c_avg, self.c_min, self.fitness = c_avg, c_min, fitness
        self._cache: dict[str, torch.Tensor] = {}

    def _matrix(self, key: str, rows: torch.Tensor) -> torch.Tensor:
        if rows is None:
            raise ValueError("this LinkMetrics was computed with keep_links=False: only c_avg, c_min and fitness exist")
        if key not in self._cache:
            full = _rows_to_matrix(rows, self._n)  # [N, N, B]
            self._cache[key] = full.permute(2, 0, 1).reshape(*self._batch, self._n, self._n)
        return self._cache[key]

    @property
    def capacity(self) -> torch.Tensor:
        return self._matrix("capacity", self._cap_rows)

    @property
    def capacity_links(self) -> torch.Tensor:
        """Capacities of the N(N-1) directed links [..., N(N-1)], in row-major order of the
        matrix without its diagonal ((0,1), (0,2), ..., (1,0), (1,2), ...): the same values as
        ``capacity[..., ~eye]``, gathered straight from the kernel's rows (no N x N matrix)."""
        if self._cap_rows is None:
            raise ValueError("this LinkMetrics was computed with keep_links=False: only c_avg, c_min and fitness exist")
        if "links" not in self._cache:
            rows = self._cap_rows.index_select(0, _pairs(self._n, self._cap_rows.device).offdiag_rows)
            self._cache["links"] = rows.t().reshape(*self._batch, rows.shape[0])
        return self._cache["links"]

    @property
    def used(self) -> torch.Tensor:
        return self._matrix("used", self._used_rows) > 0.5

    @property
    def interference_dbm(self) -> torch.Tensor:
        if self._interf is None:
            raise ValueError("this LinkMetrics was computed with keep_links=False: only c_avg, c_min and fitness exist")
        return self._interf.permute(1, 0).reshape(*self._batch, self._n)

    def __repr__(self) -> str:
        return f"LinkMetrics(batch={self._batch}, n_uavs={self._n}, fitness={self.fitness!r})"


@dataclass
class EpochMetrics:
    """Result of :func:`epoch_fitness`: means over the T timeslots, and F per timeslot."""

    fitness: torch.Tensor  # [...]
    c_avg: torch.Tensor  # [...]
    c_min: torch.Tensor  # [...]
    fitness_t: torch.Tensor  # [..., T]


# ----------------------------------------------------------------------------------------------
# input checks


def _as_float(x, name: str, dtype, device) -> torch.Tensor:
    if not isinstance(x, torch.Tensor):
        try:
            x = torch.as_tensor(x)
        except Exception as exc:  # noqa: BLE001 - re-raised with the argument's name
            raise TypeError(f"{name} must be a tensor or array of numbers, got {type(x).__name__}") from exc
    if not (x.is_floating_point() or x.dtype in (torch.int8, torch.int16, torch.int32, torch.int64, torch.uint8)):
        raise TypeError(f"{name} must hold real numbers, got dtype {x.dtype}")
    return x.to(dtype=dtype, device=device)


def _check_finite(x: torch.Tensor, name: str) -> None:
    bad = ~torch.isfinite(x)
    if bool(bad.any()):
        idx = tuple(int(i) for i in bad.nonzero()[0])
        raise ValueError(f"{name} contains NaN or infinite values (first at index {idx}: {x[idx].item()})")


#: the coarsest rounding of a UAV coordinate the model accepts (metres): float32 resolves it up
#: to |x| ~ 84 km, float64 far beyond; a scene further out must be float64 or re-centred
COORDINATE_RESOLUTION_M = 1e-2


def check_coordinates(x: torch.Tensor, name: str) -> None:
    """Raise ValueError (naming ``name``) for NaN / infinite coordinates, or for coordinates so
    large that their dtype rounds them coarser than :data:`COORDINATE_RESOLUTION_M`."""
    _check_finite(x, name)
    if x.numel() and x.is_floating_point():
        big = float(x.detach().abs().amax())
        ulp = big * torch.finfo(x.dtype).eps
        if ulp > COORDINATE_RESOLUTION_M:
            raise ValueError(
                f"{name} reach |{big:.4g}| m, where {x.dtype} rounds to {ulp:.3g} m (the model needs "
                f"{COORDINATE_RESOLUTION_M} m): pass float64 or coordinates relative to the scene "
                "(e.g. minus its centroid)"
            )


def _result_dtype(dtype, *xs) -> torch.dtype:
    if dtype is not None:
        if dtype not in (torch.float32, torch.float64):
            raise ValueError(f"dtype must be torch.float32 or torch.float64, got {dtype}")
        return dtype
    floats = [x.dtype for x in xs if isinstance(x, torch.Tensor) and x.is_floating_point()]
    if torch.float64 in floats:
        return torch.float64
    return torch.float32


def _device_of(*xs) -> torch.device:
    for x in xs:
        if isinstance(x, torch.Tensor):
            return x.device
    return torch.device("cpu")


def _prepare(positions, nulls_deg, jammer, multi_jammer: bool, dtype, validate: bool):
    dtype = _result_dtype(dtype, positions, nulls_deg, jammer)
    device = _device_of(positions, nulls_deg, jammer)
    pos = _as_float(positions, "positions", dtype, device)
    at_jammer = nulls_deg is None
    nul = pos[..., 0] if at_jammer else _as_float(nulls_deg, "nulls_deg", dtype, device)
    jam = _as_float(jammer, "jammer", dtype, device)
    if pos.dim() < 2 or pos.shape[-1] not in (2, 3):
        raise ValueError(f"positions must have shape [..., N, 2] (metres; [..., N, 3] in 3-D), got {tuple(pos.shape)}")
    dims = pos.shape[-1]
    n = pos.shape[-2]
    if n < 2:
        raise ValueError(f"positions must hold at least 2 UAVs (shape [..., N, 2]), got N = {n}")
    if nul.dim() < 1 or nul.shape[-1] != n:
        raise ValueError(f"nulls_deg must have shape [..., N] with N = {n} (from positions), got {tuple(nul.shape)}")
    if multi_jammer:
        if jam.dim() < 2 or jam.shape[-1] != dims:
            raise ValueError(
                f"with multi_jammer=True, jammer must have shape [..., J, {dims}] (as the positions), "
                f"got {tuple(jam.shape)}"
            )
    else:
        if jam.dim() < 1 or jam.shape[-1] != dims:
            raise ValueError(
                f"jammer must have shape [..., {dims}] (as the positions; pass multi_jammer=True for "
                f"[..., J, {dims}]), got {tuple(jam.shape)}"
            )
        jam = jam.unsqueeze(-2)
    try:
        batch = torch.broadcast_shapes(pos.shape[:-2], nul.shape[:-1], jam.shape[:-2])
    except RuntimeError:
        raise ValueError(
            "the leading (batch) dimensions do not broadcast: positions "
            f"{tuple(pos.shape[:-2])}, nulls_deg {tuple(nul.shape[:-1])}, jammer {tuple(jam.shape[:-2])}"
        ) from None
    if validate:
        check_coordinates(pos, "positions")
        if not at_jammer:
            _check_finite(nul, "nulls_deg")
        _check_finite(jam, "jammer")
    return pos, (None if at_jammer else nul), jam, batch, dtype, device


def _batch_last(x: torch.Tensor, batch: torch.Size, tail: tuple[int, ...]) -> torch.Tensor:
    """[..., *tail] broadcast to batch -> contiguous [*tail, B], in one strided copy from any layout."""
    b = math.prod(batch)
    nb, nt = len(batch), len(tail)
    out = torch.empty(*tail, *batch, dtype=x.dtype, device=x.device)
    out.copy_(x.expand(*batch, *tail).permute(*range(nb, nb + nt), *range(nb)))
    return out.view(*tail, b)


# ----------------------------------------------------------------------------------------------
# the kernel on batch-last tensors
#
# Links are kept as "rows": for the P = N(N-1)/2 unordered pairs (a < b), row r < P is link a -> b
# and row r + P is link b -> a. Distances, path loss and bearings are computed once per unordered
# pair, and the UAV-to-UAV received power is symmetric (the same two antenna gains and the same
# distance), so only the interference term differs between the two directions.
#
# The kernel works on Python lists of 1-D batch rows (one tensor [B] per UAV, per pair, per
# link), unrolled over the N UAVs at trace time. Every operation is then elementwise over the
# batch: in eager mode each is one contiguous vectorised pass, and under ``torch.compile`` the
# whole kernel fuses into a single loop over B that keeps every intermediate in registers (no
# gathers, concatenations or [rows, B] temporaries for the compiler to materialise).

_DB_TO_LN = math.log(10.0) / 10.0  # 10^(x/10) = exp(x * _DB_TO_LN)


@dataclass(frozen=True)
class _PairIndex:
    n: int
    a: torch.Tensor  # [P] first UAV of each unordered pair
    b: torch.Tensor  # [P] second UAV
    src: torch.Tensor  # [2P] transmitter of each directed row
    dst: torch.Tensor  # [2P] receiver of each directed row
    flat: torch.Tensor  # [2P] src * N + dst
    #: for each off-diagonal entry of the N x N matrix in row-major order, its directed row
    offdiag_rows: torch.Tensor  # [2P]


_PAIR_CACHE: dict[tuple[int, str], _PairIndex] = {}


def _pairs(n: int, device: torch.device) -> _PairIndex:
    key = (n, str(device))
    if key not in _PAIR_CACHE:
        a, b = torch.triu_indices(n, n, offset=1)
        src, dst = torch.cat([a, b]), torch.cat([b, a])
        flat = src * n + dst
        offdiag = torch.argsort(flat)  # row-major (i, j) order of the directed rows
        to = dict(device=device)
        _PAIR_CACHE[key] = _PairIndex(
            n, a.to(**to), b.to(**to), src.to(**to), dst.to(**to), flat.to(**to), offdiag.to(**to)
        )
    return _PAIR_CACHE[key]


# -- the building blocks shared with planners.exhaustive (its incremental grid search) -----------


def pair_list(n: int) -> tuple[tuple[int, int], ...]:
    """The unordered pairs (a, b), a < b, in the row order of :func:`_pairs` (and of the
    collision checks' pair rows), as Python ints: no device round trip."""
    return tuple((a, b) for a in range(n) for b in range(a + 1, n))


class Budget:
    """The link-budget constants of a configuration (dB terms shared by every link)."""

    __slots__ = (
        "uav_pat",
        "jam_pat",
        "omni",
        "d0_sq",
        "slope",
        "const",
        "jconst",
        "at_rx",
        "to_bps",
        "noise_mw",
        "truncate",
    )

    def __init__(self, cfg: RadioConfig):
        ten_n = 10.0 * cfg.pl_exponent
        pl0 = cfg.pl_d0_db - ten_n * math.log10(cfg.d0_m)
        friis = -cfg.friis_db - 20.0 * math.log10(cfg.wavelength_m)
        self.uav_pat, self.jam_pat = cfg.uav_antenna, cfg.jammer_antenna
        self.omni = isinstance(self.jam_pat, OmniPattern)
        self.d0_sq = cfg.floor_m() ** 2  # distances clamp to the floor (d0 in standard, 1e-6 m in released)
        self.slope = 0.5 * (20.0 - ten_n if cfg.released_friis else -ten_n)  # dB per log10(d^2)
        self.const = cfg.uav_power_dbm - pl0 + (friis if cfg.released_friis else 0.0)
        self.jconst = cfg.jammer_power_dbm - pl0 + (friis if cfg.released_friis else 0.0)
        self.at_rx = cfg.interference_at == "receiver"
        # log2(1 + 10^(s/10)) = softplus(s ln10 / 10) / ln2: one fused op, exact for large SINR too
        self.to_bps = cfg.bandwidth_hz / _LN2
        self.noise_mw = cfg.noise_mw()
        self.truncate = cfg.truncate_interference


def _elevation(dx, dy, dz):
    """Elevation (degrees) of the vector (dx, dy, dz): 0 exactly when dz is 0."""
    return torch.atan2(dz, torch.sqrt(dx * dx + dy * dy)) * _RAD2DEG


def _off_axis(az, el, ax_az, ax_el):
    """Angle (degrees, [0, 180]) between the direction (az, el) and the axis (ax_az, ax_el); an
    elevation None is 0. In the plane (both elevations 0) it is the plane's wrapped angle
    exactly; otherwise atan2(|d x a|, d . a), accurate at every angle."""
    flat = wrapped_angle_deg(az, ax_az)
    if el is None and ax_el is None:
        return flat
    zero = torch.zeros_like(flat)
    e = zero if el is None else torch.deg2rad(el)
    a = zero if ax_el is None else torch.deg2rad(ax_el)
    d = torch.deg2rad(flat)
    ce, se, ca, sa, cd, sd = torch.cos(e), torch.sin(e), torch.cos(a), torch.sin(a), torch.cos(d), torch.sin(d)
    cross = torch.sqrt((ce * sd * sa) ** 2 + (se * ca - ce * cd * sa) ** 2 + (ce * sd * ca) ** 2)
    ang = torch.atan2(cross, ce * cd * ca + se * sa) * _RAD2DEG
    return torch.where((e == 0) & (a == 0), flat, ang)


def _jammer_lobes(xs, ys, jxs, jys, zs=None, jzs=None) -> list:
    """Each jammer's main-lobe bearing (degrees): toward the swarm's centroid; in 3-D (``zs``,
    ``jzs`` given) a pair (azimuth, elevation)."""
    n = len(xs)
    cx, cy = sum(xs) / n, sum(ys) / n
    if zs is None:
        return [torch.atan2(cy - jy, cx - jx) * _RAD2DEG for jx, jy in zip(jxs, jys)]
    cz = sum(zs) / n
    return [
        (torch.atan2(cy - jy, cx - jx) * _RAD2DEG, _elevation(cx - jx, cy - jy, cz - jz))
        for jx, jy, jz in zip(jxs, jys, jzs)
    ]


def _jammer_terms(bud: Budget, x, y, jxs, jys, lobes, shadow=None, z=None, jzs=None):
    """Per jammer k: the bearing jammer -> UAV (degrees), its elevation (3-D; None in the
    plane) and the power the UAV at (x, y[, z]) receives before its own antenna (dBm: path
    loss, the jammer's antenna gain, shadowing). Returns (bearings, elevations or None, powers)."""
    psis, els, p0s = [], [], []
    for k, (jx, jy) in enumerate(zip(jxs, jys)):
        ex, ey = x - jx, y - jy  # jammer -> UAV
        psis.append(torch.atan2(ey, ex) * _RAD2DEG)
        d2 = ex * ex + ey * ey
        if z is None:
            g = bud.jam_pat.gain if bud.omni else bud.jam_pat.gain_db(wrapped_angle_deg(psis[k], lobes[k]))
        else:
            ez = z - jzs[k]
            els.append(_elevation(ex, ey, ez))
            d2 = d2 + ez * ez
            g = bud.jam_pat.gain if bud.omni else bud.jam_pat.gain_db(_off_axis(psis[k], els[k], *lobes[k]))
        p = torch.log10(torch.clamp_min(d2, bud.d0_sq)) * bud.slope + bud.jconst + g
        p0s.append(p if shadow is None else p - shadow[k])
    return psis, (els if z is not None else None), p0s


def _strongest_null(psis, p0s, els=None):
    """The reverse bearing (UAV -> jammer, degrees in (0, 360]) of the strongest jammer; in 3-D
    (``els``) the pair (that bearing, the elevation UAV -> jammer)."""
    null, best = psis[0], p0s[0]
    el = None if els is None else els[0]
    for k, (psi, p) in enumerate(zip(psis[1:], p0s[1:]), start=1):
        stronger = p > best
        null, best = torch.where(stronger, psi, null), torch.maximum(best, p)
        if els is not None:
            el = torch.where(stronger, els[k], el)
    return null + 180.0 if els is None else (null + 180.0, -el)


def jammer_at(bud: Budget, x, y, null, jxs, jys, lobes, shadow=None, z=None, jzs=None):
    """What one UAV at (x, y) receives from the jammers: (its null, the interference in dBm, the
    interference plus noise in dB). ``null`` None points the null at the strongest jammer (the
    largest received power before the UAV's own antenna: path loss, the jammer's antenna gain and
    shadowing; with one jammer, the jammer); ``lobes`` (one per jammer, ignored for an omni
    jammer) as :func:`_jammer_lobes` gives them; ``shadow`` [J, ...] or None. Elementwise: every
    argument broadcasts. In 3-D (``z``, ``jzs``) a computed null points at the jammer in
    azimuth and elevation and is returned as (azimuth, elevation); a given ``null`` is an
    azimuth with a horizontal axis."""
    psis, els, p0s = _jammer_terms(bud, x, y, jxs, jys, lobes, shadow, z, jzs)
    if null is None:
        null = _strongest_null(psis, p0s, els)
    if els is None:
        rx = [p + bud.uav_pat.gain_db(wrapped_angle_deg(psi + 180.0, null)) for psi, p in zip(psis, p0s)]
    else:
        n_az, n_el = null if isinstance(null, tuple) else (null, None)
        rx = [p + bud.uav_pat.gain_db(_off_axis(psi + 180.0, -el, n_az, n_el)) for psi, el, p in zip(psis, els, p0s)]
    i_dbm = rx[0] if len(rx) == 1 else torch.log10(sum(torch.exp(p * _DB_TO_LN) for p in rx)) * 10.0  # mW sum
    return null, *_with_noise(bud, i_dbm)


def _with_noise(bud: Budget, i_dbm):
    """(the interference in dBm, truncated in the released preset; interference plus noise in dB)."""
    if bud.truncate:
        i_dbm = torch.trunc(i_dbm)
    return i_dbm, torch.log10(torch.exp(i_dbm * _DB_TO_LN) + bud.noise_mw) * 10.0


def pair_signal(bud: Budget, xa, ya, xb, yb, th_a, th_b, za=None, zb=None):
    """Received UAV power (dBm) of the pair a -> b, before shadowing (symmetric: the same b -> a).
    In 3-D (``za``, ``zb``) the nulls may be (azimuth, elevation) pairs."""
    dx, dy = xb - xa, yb - ya  # a -> b
    phi = torch.atan2(dy, dx) * _RAD2DEG
    if za is None:
        s = torch.log10(torch.clamp_min(dx * dx + dy * dy, bud.d0_sq)) * bud.slope + bud.const
        return (
            s
            + bud.uav_pat.gain_db(wrapped_angle_deg(phi, th_a))
            + bud.uav_pat.gain_db(wrapped_angle_deg(phi + 180.0, th_b))
        )
    dz = zb - za
    e = _elevation(dx, dy, dz)
    s = torch.log10(torch.clamp_min(dx * dx + dy * dy + dz * dz, bud.d0_sq)) * bud.slope + bud.const
    (a_az, a_el), (b_az, b_el) = (t if isinstance(t, tuple) else (t, None) for t in (th_a, th_b))
    return (
        s
        + bud.uav_pat.gain_db(_off_axis(phi, e, a_az, a_el))
        + bud.uav_pat.gain_db(_off_axis(phi + 180.0, -e, b_az, b_el))
    )


def capacity(bud: Budget, sig, noise_in):
    """Shannon capacity (bit/s) of a link with received power ``sig`` and interference plus noise ``noise_in`` (dB)."""
    return torch.nn.functional.softplus((sig - noise_in) * _DB_TO_LN, threshold=30.0) * bud.to_bps


def count_links(cap: dict, n: int, routed: bool, dtype):
    """(used per unordered pair as 0/1 floats or None, C_avg, C_min) of the capacities ``cap[(i, j)]``."""
    pairs = pair_list(n)
    if not routed:
        c_avg = sum(cap.values()) / (2 * len(pairs))
        c_min = None
        for c in cap.values():
            c_min = c if c_min is None else torch.minimum(c_min, c)
        return None, c_avg, c_min
    # Floyd-Warshall on weights 1/C; an edge is on a shortest path iff the direct edge is one
    order = [(a, b) for a, b in pairs] + [(b, a) for a, b in pairs]
    w = {key: torch.reciprocal(c) for key, c in cap.items()}
    dist = dict(w)
    for k in range(n):
        for i, j in order:
            if k != i and k != j:
                dist[(i, j)] = torch.minimum(dist[(i, j)], dist[(i, k)] + dist[(k, j)])
    # dist <= w always holds, so >= means ==; an edge counts with its reverse (0/1 floats: bool ops are slow on CPU)
    used_pair = [
        torch.maximum(torch.ge(dist[(a, b)], w[(a, b)]).to(dtype), torch.ge(dist[(b, a)], w[(b, a)]).to(dtype))
        for a, b in pairs
    ]
    big = torch.finfo(dtype).max
    total = sum(u * (cap[(a, b)] + cap[(b, a)]) for u, (a, b) in zip(used_pair, pairs))
    c_avg = total / (sum(used_pair) * 2.0)
    c_min = None
    for u, (a, b) in zip(used_pair, pairs):
        m = torch.minimum(cap[(a, b)], cap[(b, a)]) + (1.0 - u) * big
        c_min = m if c_min is None else torch.minimum(c_min, m)
    return used_pair, c_avg, c_min


def _kernel(x, y, th, jx, jy, cfg: RadioConfig, routed: bool, shadow_uav, shadow_jam, keep_links: bool = True):
    """x, y, th: [N, B] (th None: every null at the UAV's strongest jammer); jx, jy: [J, B]; shadow_uav
    [2P, B] / shadow_jam [J, N, B] or None.

    Returns capacity rows [2P, B], used rows [2P, B] (0/1 floats), interference_dbm [N, B], and
    c_avg, c_min, fitness [B] (the first three None with ``keep_links=False``).
    """
    bud = Budget(cfg)
    n = x.shape[0]
    pairs = pair_list(n)
    n_pairs = len(pairs)
    xs, ys, jxs, jys = x.unbind(0), y.unbind(0), jx.unbind(0), jy.unbind(0)
    lobes = None if bud.omni else _jammer_lobes(xs, ys, jxs, jys)
    # ---- jammer k -> UAV j: bearing, path loss, both antenna gains; the nulls at the strongest jammer when th is None
    ths, interf, in_db = [], [], []
    for j in range(n):
        null, i_dbm, noise_j = jammer_at(
            bud,
            xs[j],
            ys[j],
            None if th is None else th[j],
            jxs,
            jys,
            lobes,
            None if shadow_jam is None else shadow_jam[:, j],
        )
        ths.append(null)
        interf.append(i_dbm)
        in_db.append(noise_j)

    # ---- UAV <-> UAV: one received power per unordered pair (symmetric), two capacities
    cap: dict[tuple[int, int], torch.Tensor] = {}
    for r, (a, b) in enumerate(pairs):
        s = pair_signal(bud, xs[a], ys[a], xs[b], ys[b], ths[a], ths[b])
        for row, (i, j) in ((r, (a, b)), (r + n_pairs, (b, a))):
            sig = s if shadow_uav is None else s - shadow_uav[row]
            cap[(i, j)] = capacity(bud, sig, in_db[j] if bud.at_rx else in_db[i])
    order = [(a, b) for a, b in pairs] + [(b, a) for a, b in pairs]

    # ---- counted links
    used_pair, c_avg, c_min = count_links(cap, n, routed, x.dtype)
    fitness = fitness_of(c_avg, c_min, cfg)
    if not keep_links:  # nothing per link leaves the kernel (a compiled graph then never writes them out)
        return None, None, None, c_avg, c_min, fitness
    cap_rows = torch.stack([cap[key] for key in order])
    used_rows = torch.ones_like(cap_rows) if used_pair is None else torch.stack(used_pair + used_pair)
    return cap_rows, used_rows, torch.stack(interf), c_avg, c_min, fitness


def _kernel_dense(
    x, y, th, jx, jy, cfg: RadioConfig, routed: bool, shadow_uav, shadow_jam, keep_links: bool = True, z=None, jz=None
):
    """The same computation as :func:`_kernel`, tensorized over the UAVs and pairs instead of
    unrolled in Python: link tensors ``[P, B]`` and a batched min-plus Floyd-Warshall over
    ``[N, N, B]`` (N passes). Its graph does not grow with N, so it is the path for large
    swarms (``_DENSE_FROM_N``) and for 3-D flight (``z`` [N, B], ``jz`` [J, B]); same
    arguments and results as :func:`_kernel`."""
    bud = Budget(cfg)
    n = x.shape[0]
    idx = _pairs(n, x.device)
    a, b = idx.a, idx.b
    three = z is not None
    jzs = list(jz.unsqueeze(1).unbind(0)) if three else None
    lobes = (
        None
        if bud.omni
        else _jammer_lobes(
            [x.mean(0)],
            [y.mean(0)],
            list(jx.unbind(0)),
            list(jy.unbind(0)),
            [z.mean(0)] if three else None,
            list(jz.unbind(0)) if three else None,
        )
    )
    if lobes is not None:
        lobes = [tuple(c.unsqueeze(0) for c in lo) if three else lo.unsqueeze(0) for lo in lobes]
    shadow = None if shadow_jam is None else list(shadow_jam.unbind(0))  # per jammer, [N, B]
    ths, interf, in_db = jammer_at(
        bud, x, y, th, list(jx.unsqueeze(1).unbind(0)), list(jy.unsqueeze(1).unbind(0)), lobes, shadow, z, jzs
    )  # [N, B]
    if isinstance(ths, tuple):  # 3-D nulls at the jammer: (azimuth, elevation)
        th_a, th_b = (ths[0][a], ths[1][a]), (ths[0][b], ths[1][b])
    else:
        th_a, th_b = ths[a], ths[b]
    s = pair_signal(bud, x[a], y[a], x[b], y[b], th_a, th_b, z[a] if three else None, z[b] if three else None)
    sig = torch.cat([s, s]) if shadow_uav is None else torch.cat([s, s]) - shadow_uav  # directed rows a->b, then b->a
    src, dst = idx.src, idx.dst
    cap_rows = capacity(bud, sig, in_db[dst] if bud.at_rx else in_db[src])  # [2P, B]
    used, c_avg, c_min = _route_dense(cap_rows, idx, routed)
    fitness = fitness_of(c_avg, c_min, cfg)
    if not keep_links:
        return None, None, None, c_avg, c_min, fitness
    used_rows = torch.ones_like(cap_rows) if used is None else torch.cat([used, used])
    return cap_rows, used_rows, interf, c_avg, c_min, fitness


def _route_dense(cap_rows, idx: _PairIndex, routed: bool):
    """(used per unordered pair [P, B] as 0/1 floats or None, C_avg, C_min) of the directed
    capacity rows [2P, B]: a batched min-plus Floyd-Warshall over [N, N, B] on weights 1/C."""
    n, n_pairs, dtype, device = idx.n, idx.a.numel(), cap_rows.dtype, cap_rows.device
    c_ab, c_ba = cap_rows[:n_pairs], cap_rows[n_pairs:]
    if not routed:
        return None, cap_rows.mean(0), cap_rows.amin(0)
    big = torch.finfo(dtype).max
    w = torch.full((n * n, cap_rows.shape[1]), math.inf, dtype=dtype, device=device)
    w[idx.flat] = torch.reciprocal(cap_rows)
    w = w.view(n, n, -1)
    dist = w.clone()
    diag = torch.arange(n, device=device)
    dist[diag, diag] = 0.0
    needs_grad = torch.is_grad_enabled() and dist.requires_grad
    for k in range(n):  # min-plus relaxation through node k, all pairs at once (row and column k stay)
        via = dist[:, k : k + 1] + dist[k : k + 1]
        dist = torch.minimum(dist, via) if needs_grad else torch.minimum(dist, via, out=dist)
    on_path = torch.ge(dist.view(n * n, -1)[idx.flat], w.view(n * n, -1)[idx.flat]).to(dtype)  # [2P, B]
    used = torch.maximum(on_path[:n_pairs], on_path[n_pairs:])  # [P, B]
    c_avg = (used * (c_ab + c_ba)).sum(0) / (used.sum(0) * 2.0)
    c_min = (torch.minimum(c_ab, c_ba) + (1.0 - used) * big).amin(0)
    return used, c_avg, c_min


def _kernel_array(
    x, y, th, jx, jy, cfg: RadioConfig, routed: bool, shadow_uav, shadow_jam, keep_links: bool = True, z=None, jz=None
):
    """The kernel for UAVs with an adaptive array (``antenna.ArrayAntenna``); same arguments and
    results as :func:`_kernel_dense` (``th`` must be None: the array computes its weights; in 3-D
    ``z`` [N, B], ``jz`` [J, B]: every steering vector at its direction's elevation, the 3-D
    distances, the jammers' lobes at the swarm's 3-D centroid).

    Every UAV nulls its K = min(J, M - 1) strongest jammers (by the power received before its
    antenna): Q_i, an orthonormal basis of their steering vectors (Gram-Schmidt, strongest first).
    For the directed link i -> j it steers toward j inside their complement: w_ij = (I - Q_i Q_i^H)
    a(phi_ij), whose gain toward j is |w_ij|^2. The link's received power uses both ends' gains
    (|w_ij|^2 |w_ji|^2, symmetric); the interference of link i -> j is what the receiver j hears
    through w_ji (the transmitter i through w_ij with ``interference_at="transmitter"``): every
    jammer's power times |w^H a(beta)|^2 / |w|^2, floored at ``floor_db``. The interference per
    UAV that ``keep_links`` returns is the largest over the links it receives on."""
    bud = Budget(cfg)  # (link_metrics refuses given null angles for an array before this)
    arr = bud.uav_pat
    n, b = x.shape
    idx = _pairs(n, x.device)
    src, dst, n_pairs = idx.src, idx.dst, idx.a.numel()
    n_jam = jx.shape[0]
    three = z is not None
    lobes = (
        None
        if bud.omni
        else _jammer_lobes(
            [x.mean(0)],
            [y.mean(0)],
            list(jx.unbind(0)),
            list(jy.unbind(0)),
            [z.mean(0)] if three else None,
            list(jz.unbind(0)) if three else None,
        )
    )
    if lobes is not None:
        lobes = [tuple(c.unsqueeze(0) for c in lo) if three else lo.unsqueeze(0) for lo in lobes]
    psis, els, p0s = _jammer_terms(
        bud,
        x,
        y,
        list(jx.unsqueeze(1).unbind(0)),
        list(jy.unsqueeze(1).unbind(0)),
        lobes,
        None if shadow_jam is None else list(shadow_jam.unbind(0)),
        z,
        list(jz.unsqueeze(1).unbind(0)) if three else None,
    )
    beta = torch.stack(psis) + 180.0  # [J, N, B]: UAV -> jammer
    beta_el = -torch.stack(els) if three else None  # [J, N, B]: its elevation seen from the UAV
    p0 = torch.stack(p0s)  # [J, N, B]
    k_null = min(n_jam, arr.max_nulls)
    order = torch.argsort(p0, dim=0, descending=True)[:k_null]
    basis = []
    for v in arr.steering(beta.gather(0, order), None if beta_el is None else beta_el.gather(0, order)).unbind(0):
        # [N, B, M] each, strongest first
        for q in basis:
            v = v - q * (q.conj() * v).sum(-1, keepdim=True)
        norm = v.abs().square().sum(-1, keepdim=True).sqrt()
        basis.append(
            torch.where(norm > 1e-6, v / norm.clamp_min(1e-30), torch.zeros_like(v))
        )  # a repeated bearing: no new null
    dx, dy = x[dst] - x[src], y[dst] - y[src]  # [2P, B]
    dz = z[dst] - z[src] if three else None
    r = arr.steering(torch.atan2(dy, dx) * _RAD2DEG, _elevation(dx, dy, dz) if three else None)  # [2P, B, M]
    for q in basis:
        qs = q[src]
        r = r - qs * (qs.conj() * r).sum(-1, keepdim=True)
    g_lin = r.abs().square().sum(-1)  # [2P, B]: the gain toward the partner, |w|^2
    floor = arr.floor_db
    g_db = (torch.log10(g_lin.clamp_min(1e-30)) * 10.0).clamp_min(floor)
    d2 = dx[:n_pairs] ** 2 + dy[:n_pairs] ** 2
    if three:
        d2 = d2 + dz[:n_pairs] ** 2
    base = torch.log10(torch.clamp_min(d2, bud.d0_sq)) * bud.slope + bud.const
    s = base + g_db[:n_pairs] + g_db[n_pairs:]  # [P, B], a -> b (= b -> a)
    sig = torch.cat([s, s]) if shadow_uav is None else torch.cat([s, s]) - shadow_uav
    hear = (
        (r.conj().unsqueeze(0) * arr.steering(beta[:, src], None if beta_el is None else beta_el[:, src]))
        .sum(-1)
        .abs()
        .square()
    )  # [J, 2P, B]
    g_jam = (torch.log10((hear / g_lin.clamp_min(1e-30)).clamp_min(1e-30)) * 10.0).clamp_min(floor)
    p = p0[:, src] + g_jam
    i_row = p[0] if n_jam == 1 else torch.log10(torch.exp(p * _DB_TO_LN).sum(0)) * 10.0  # at each row's src
    i_row, in_row = _with_noise(bud, i_row)
    flip = torch.cat([torch.arange(n_pairs, 2 * n_pairs), torch.arange(n_pairs)]).to(x.device)  # row i->j <-> j->i
    cap_rows = capacity(bud, sig, in_row[flip] if bud.at_rx else in_row)
    used, c_avg, c_min = _route_dense(cap_rows, idx, routed)
    fitness = fitness_of(c_avg, c_min, cfg)
    if not keep_links:
        return None, None, None, c_avg, c_min, fitness
    heard = i_row[flip] if bud.at_rx else i_row  # the interference of each link at its receiving (or sending) end
    end = dst if bud.at_rx else src
    interf = torch.full((n, b), -math.inf, dtype=x.dtype, device=x.device).scatter_reduce_(
        0, end.unsqueeze(1).expand(-1, b), heard, reduce="amax"
    )
    used_rows = torch.ones_like(cap_rows) if used is None else torch.cat([used, used])
    return cap_rows, used_rows, interf, c_avg, c_min, fitness


#: swarms of this many UAVs and more take the tensorized kernel (benchmarks/scaling.py: the two
#: are level at 8-12 UAVs; the unrolled one is 1.3-1.6x faster at 4, the tensorized 1.8x at 16)
_DENSE_FROM_N = 16
#: samples per chunk of the tensorized kernel: N * N * chunk about this many values (1 MiB in float32)
_DENSE_CHUNK_ELEMENTS = 1 << 18
#: samples per chunk of the array kernel: J * 2P * M * chunk about this many complex values (measured
#: best of 2^14 .. 2^22 on 2 cores: 2^20, 8 MiB per temporary in complex64)
_ARRAY_CHUNK_ELEMENTS = 1 << 20


def _rows_to_matrix(rows: torch.Tensor, n: int) -> torch.Tensor:
    """[2P, B] link rows -> [N, N, B] with zeros (False) on the diagonal."""
    idx = _pairs(n, rows.device)
    full = torch.zeros(n * n, rows.shape[-1], dtype=rows.dtype, device=rows.device)
    full.index_copy_(0, idx.flat, rows)
    return full.view(n, n, -1)


def fitness_of(c_avg, c_min, cfg: RadioConfig):
    if cfg.alpha == 1.0 and cfg.beta == 1.0:
        return c_avg * c_min
    return torch.pow(c_avg, cfg.alpha) * torch.pow(c_min, cfg.beta)


# ----------------------------------------------------------------------------------------------
# optional torch.compile of the kernel

_COMPILE = {"enabled": os.environ.get("UAVSWARM_COMPILE", "0") == "1", "fn": None, "dense": None}


def set_compile(enabled: bool = True) -> None:
    """Run the kernel through ``torch.compile`` (inductor): about 3x the eager throughput on
    CPU, after a compilation of roughly 20 s per configuration and chunk width (widths are
    padded to powers of two from 1,024 up, so a process compiles a handful of graphs). Needs a
    C++ compiler at run time (CPU) or Triton (CUDA). Also enabled by ``UAVSWARM_COMPILE=1``.
    Results agree with the eager kernel to float rounding (about 1e-5 relative in float32)."""
    _COMPILE["enabled"] = bool(enabled)


def compile_enabled() -> bool:
    return _COMPILE["enabled"]


def _kernel_for(n: int):
    """The kernel for swarms of n UAVs: unrolled below ``_DENSE_FROM_N`` (faster there), tensorized from it."""
    return _kernel_dense if n >= _DENSE_FROM_N else _kernel


def _raise_recompile_limit() -> None:
    # one graph per (chunk width, keep_links, nulls given or at the jammer, config): more than
    # dynamo's default of 8 recompilations, after which it would silently fall back to eager
    import torch._dynamo as dynamo

    for key in ("recompile_limit", "cache_size_limit"):  # the name changed across torch versions
        if hasattr(dynamo.config, key):
            setattr(dynamo.config, key, max(getattr(dynamo.config, key), 64))


def _compiled_kernel(n: int = 4):
    """The kernel for n UAVs through torch.compile (one compiled function per path)."""
    key = "dense" if n >= _DENSE_FROM_N else "fn"
    if _COMPILE[key] is None:
        _raise_recompile_limit()
        _COMPILE[key] = torch.compile(_kernel_dense if key == "dense" else _kernel, dynamic=False)
    return _COMPILE[key]


def _padded_width(width: int, chunk: int) -> int:
    w = 1024
    while w < width:
        w *= 2
    return min(max(w, width), max(chunk, width))


# ----------------------------------------------------------------------------------------------
# public API


def draw_shadowing(
    batch_shape,
    n_uavs: int,
    cfg: RadioConfig,
    generator: torch.Generator,
    *,
    n_jammers: int = 1,
    dtype=torch.float32,
    device=None,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Log-normal shadowing draws chi ~ N(0, sigma^2) dB: ([..., N, N] UAV links, [..., J, N] jammer links).

    Each directed UAV link and each jammer-UAV link has its own draw; the diagonal is zero.
    """
    if not isinstance(generator, torch.Generator):
        raise TypeError(f"shadowing needs an explicit torch.Generator, got {generator!r}")
    device = generator.device if device is None else device
    batch_shape = tuple(batch_shape)
    s_uav = torch.randn(*batch_shape, n_uavs, n_uavs, generator=generator, dtype=dtype, device=device)
    s_uav = s_uav * cfg.shadowing_sigma_db
    s_uav = s_uav * (1.0 - torch.eye(n_uavs, dtype=dtype, device=device))
    s_jam = torch.randn(*batch_shape, n_jammers, n_uavs, generator=generator, dtype=dtype, device=device)
    return s_uav, s_jam * cfg.shadowing_sigma_db


def link_metrics(
    positions,
    nulls_deg,
    jammer,
    cfg: RadioConfig | None = None,
    links: str = "routed",
    *,
    multi_jammer: bool = False,
    generator: torch.Generator | None = None,
    shadowing: tuple[torch.Tensor, torch.Tensor] | None = None,
    dtype: torch.dtype | None = None,
    chunk_size: int = 1 << 16,
    validate: bool = True,
    keep_links: bool = True,
) -> LinkMetrics:
    """Score swarms: capacities of every directed link, the counted links, C_avg, C_min, fitness.

    positions [..., N, 2] m; nulls_deg [..., N] degrees, or ``"jammer"`` (every null points at the
    single jammer) or ``"strongest"`` (each UAV's null at the jammer it receives most strongly
    before its own antenna; the same as "jammer" with one jammer): computed inside the kernel from
    the bearings it needs anyway. jammer [..., 2] m, or [..., J, 2] with ``multi_jammer=True``
    (interference of the J jammers summed in mW; each jammer's main lobe at the swarm's centroid).
    Leading dims broadcast.
    ``links``: ``"routed"`` (edges on the all-pairs shortest paths of weight 1/C, and their
    reverses) or ``"all"``. Float32 unless an input is float64 or ``dtype`` says otherwise; the
    device is the inputs'. With ``cfg.shadowing_sigma_db > 0`` pass ``generator`` (draws made by
    :func:`draw_shadowing` over the whole batch) or ``shadowing`` explicitly. ``validate=False``
    skips the NaN/inf scan (it synchronises on CUDA). ``keep_links=False`` keeps only c_avg,
    c_min and fitness (the GA's hot path: no per-link outputs are stored).
    """
    cfg = RadioConfig.preset("standard") if cfg is None else cfg
    if not isinstance(cfg, RadioConfig):
        raise TypeError(f"cfg must be a RadioConfig, got {type(cfg).__name__}")
    if links not in LINK_MODES:
        raise ValueError(f"unknown links mode {links!r}; expected one of {list(LINK_MODES)}")
    if not (isinstance(chunk_size, int) and chunk_size > 0):
        raise ValueError(f"chunk_size must be a positive int, got {chunk_size!r}")
    if isinstance(nulls_deg, str):
        if nulls_deg not in NULL_POLICIES:
            raise ValueError(
                f"nulls_deg must be a tensor of degrees or one of {list(NULL_POLICIES)}, got {nulls_deg!r}"
            )
        if multi_jammer and nulls_deg == "jammer":
            raise ValueError(
                "nulls_deg='jammer' is ambiguous with several jammers: pass 'strongest' (each UAV's "
                "strongest jammer) or the null angles"
            )
        nulls_deg = None
    pos, nul, jam, batch, dtype, device = _prepare(positions, nulls_deg, jammer, multi_jammer, dtype, validate)
    n, n_jam = pos.shape[-2], jam.shape[-2]

    shadow_uav = shadow_jam = None
    if shadowing is None and cfg.shadowing_sigma_db > 0:
        if generator is None:
            raise ValueError(
                f"cfg.shadowing_sigma_db = {cfg.shadowing_sigma_db} > 0 needs generator=torch.Generator(...) "
                "or shadowing=draw_shadowing(...), so runs are reproducible"
            )
        shadowing = draw_shadowing(batch, n, cfg, generator, n_jammers=n_jam, dtype=dtype, device=device)
    if shadowing is not None:
        s_u, s_j = (torch.as_tensor(s, dtype=dtype, device=device) for s in shadowing)
        if s_u.shape[-2:] != (n, n) or s_j.shape[-2:] != (n_jam, n):
            raise ValueError(
                f"shadowing must be ([..., {n}, {n}], [..., {n_jam}, {n}]), got {tuple(s_u.shape)}, {tuple(s_j.shape)}"
            )
        shadow_uav = _batch_last(s_u, batch, (n, n)).reshape(n * n, -1)[_pairs(n, device).flat]
        shadow_jam = _batch_last(s_j, batch, (n_jam, n))

    dims = pos.shape[-1]
    xyz = _batch_last(pos.transpose(-1, -2), batch, (dims, n)).unbind(0)  # [N, B] each
    x, y = xyz[0], xyz[1]
    th = None if nul is None else _batch_last(nul, batch, (n,))
    jxyz = _batch_last(jam.transpose(-1, -2), batch, (dims, n_jam)).unbind(0)
    jx, jy = jxyz[0], jxyz[1]
    three = dims == 3
    b = x.shape[-1]
    routed = links == "routed"

    array = isinstance(cfg.uav_antenna, ArrayAntenna)
    if three and not array:  # 3-D flight: the tensorized kernel, eager (its graph holds the elevation terms)
        kernel = _kernel_dense
    elif array:  # per-link weights: [J, 2P, chunk, M] complex temporaries (eager: not compiled; 3-D too)
        if nul is not None:
            raise ValueError(
                "an array antenna computes its own weights (steered to each partner, nulls at the "
                "strongest jammers): pass nulls_deg='strongest', not null angles"
            )
        kernel = _kernel_array
        chunk_size = min(chunk_size, max(64, _ARRAY_CHUNK_ELEMENTS // (n * (n - 1) * cfg.uav_antenna.elements * n_jam)))
    else:
        kernel = _compiled_kernel(n) if _COMPILE["enabled"] else _kernel_for(n)
    if (n >= _DENSE_FROM_N or three) and not array:  # the tensorized kernel's [N, N, chunk] tensors stay in cache
        chunk_size = min(chunk_size, max(64, _DENSE_CHUNK_ELEMENTS // (n * n)))
    parts = None
    for s in range(0, b, chunk_size):
        sl = slice(s, min(b, s + chunk_size))
        args = [
            x[:, sl],
            y[:, sl],
            None if th is None else th[:, sl],
            jx[:, sl],
            jy[:, sl],
            None if shadow_uav is None else shadow_uav[..., sl],
            None if shadow_jam is None else shadow_jam[..., sl],
        ]
        if three:
            args += [xyz[2][:, sl], jxyz[2][:, sl]]
        width = sl.stop - sl.start
        pad = _padded_width(width, chunk_size) if _COMPILE["enabled"] and not (array or three) else width
        if pad > width:  # compiled: pad to a few fixed widths, one graph per width rather than per batch size
            args = [
                None if a is None else torch.cat([a, a[..., :1].expand(*a.shape[:-1], pad - width)], -1) for a in args
            ]
        part = kernel(*args[:5], cfg, routed, args[5], args[6], keep_links, *args[7:])
        if pad == width and b == width:  # one chunk, no padding: the kernel's tensors are the result
            parts = list(part)
            break
        part = [None if p is None else p[..., :width] for p in part]
        if parts is None:
            parts = [None if p is None else torch.empty(*p.shape[:-1], b, dtype=p.dtype, device=device) for p in part]
        for o, p in zip(parts, part):
            if p is not None:
                o[..., sl] = p
    cap, used, interf, c_avg, c_min, fit = parts
    if not keep_links:
        cap = used = interf = None
    return LinkMetrics(cap, used, interf, c_avg.reshape(batch), c_min.reshape(batch), fit.reshape(batch), batch, n)


def nulls_toward(positions, target) -> torch.Tensor:
    """Null direction (degrees) of each UAV pointing at ``target``: positions [..., N, 2], target [..., 2]."""
    positions = torch.as_tensor(positions)
    target = torch.as_tensor(target, dtype=positions.dtype, device=positions.device)
    if positions.dim() < 2 or positions.shape[-1] != 2:
        raise ValueError(f"positions must have shape [..., N, 2], got {tuple(positions.shape)}")
    if target.dim() < 1 or target.shape[-1] != 2:
        raise ValueError(f"target must have shape [..., 2], got {tuple(target.shape)}")
    d = target.unsqueeze(-2) - positions
    return torch.atan2(d[..., 1], d[..., 0]) * _RAD2DEG


def nulls_at_strongest(positions, jammer, cfg: RadioConfig | None = None, *, shadowing_jam=None) -> torch.Tensor:
    """Null direction (degrees, in [-180, 180)) of each UAV pointing at its strongest jammer:
    positions [..., N, 2], jammer [..., J, 2] (leading dims broadcast), ``shadowing_jam`` [..., J, N]
    dB or None. The strongest is the largest received power before the UAV's own antenna (path
    loss, the jammer's antenna gain with its main lobe at the swarm's centroid, shadowing), the
    choice the kernel makes with ``nulls_deg="strongest"``; with one jammer, the bearing to it.
    In 3-D (positions [..., N, 3], jammer [..., J, 3]) the azimuth of the null (the kernel points
    it at the jammer in elevation too)."""
    cfg = RadioConfig.preset("standard") if cfg is None else cfg
    pos = torch.as_tensor(positions)
    jam = torch.as_tensor(jammer, dtype=pos.dtype, device=pos.device)
    if pos.dim() < 2 or pos.shape[-1] not in (2, 3):
        raise ValueError(f"positions must have shape [..., N, 2] (or [..., N, 3]), got {tuple(pos.shape)}")
    if jam.dim() < 2 or jam.shape[-1] != pos.shape[-1]:
        raise ValueError(f"jammer must have shape [..., J, {pos.shape[-1]}], got {tuple(jam.shape)}")
    bud = Budget(cfg)
    three = pos.shape[-1] == 3
    x, y = pos[..., 0], pos[..., 1]  # [..., N]
    z = pos[..., 2] if three else None
    jxs, jys = list(jam[..., 0:1].unbind(-2)), list(jam[..., 1:2].unbind(-2))  # per jammer [..., 1]
    jzs = list(jam[..., 2:3].unbind(-2)) if three else None
    lobes = (
        None
        if bud.omni
        else _jammer_lobes(
            [x.mean(-1, keepdim=True)],
            [y.mean(-1, keepdim=True)],
            jxs,
            jys,
            [z.mean(-1, keepdim=True)] if three else None,
            jzs,
        )
    )
    shadow = None if shadowing_jam is None else list(torch.as_tensor(shadowing_jam, dtype=pos.dtype).unbind(-2))
    psis, els, p0s = _jammer_terms(bud, x, y, jxs, jys, lobes, shadow, z, jzs)
    null = _strongest_null(psis, p0s, els)
    null = null[0] if isinstance(null, tuple) else null
    return torch.remainder(null + 180.0, 360.0) - 180.0


def epoch_fitness(
    trajectory,
    nulls,
    jammer,
    cfg: RadioConfig | None = None,
    links: str = "routed",
    *,
    multi_jammer: bool = False,
    **kwargs,
) -> EpochMetrics:
    """Mean over the T timeslots of F_t (and of C_avg, C_min): trajectory [..., T, N, 2].

    ``nulls``: a tensor broadcasting to [..., T, N] (degrees; e.g. [..., T, N] per timeslot, or
    [..., 1, N] held over the epoch), or the string ``"jammer"``: every UAV points its null at
    the jammer at every timeslot (one jammer only). ``jammer``: [..., 2] (held over the epoch;
    or [..., J, 2] with ``multi_jammer=True``). Other keywords go to :func:`link_metrics`.
    """
    traj = torch.as_tensor(trajectory)
    if not traj.is_floating_point():
        traj = traj.to(torch.float32)
    if traj.dim() < 3 or traj.shape[-1] != 2:
        raise ValueError(f"trajectory must have shape [..., T, N, 2], got {tuple(traj.shape)}")
    jam = torch.as_tensor(jammer)
    jam_t = jam.unsqueeze(-3) if multi_jammer else jam.unsqueeze(-2)  # insert the timeslot axis
    if isinstance(nulls, str) and nulls != "jammer":
        raise ValueError(f"nulls must be a tensor of degrees or 'jammer', got {nulls!r}")
    m = link_metrics(traj, nulls, jam_t, cfg, links, multi_jammer=multi_jammer, **kwargs)
    return EpochMetrics(
        fitness=m.fitness.mean(dim=-1),
        c_avg=m.c_avg.mean(dim=-1),
        c_min=m.c_min.mean(dim=-1),
        fitness_t=m.fitness,
    )
