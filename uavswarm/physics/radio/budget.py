"""uavswarm.physics.radio.budget: the link budget's building blocks, on batch-last rows.

The pair index of N UAVs, the configuration's dB constants (:class:`Budget`), the jammers' lobes and
received power at a UAV (:func:`jammer_at`), a pair's received signal (:func:`pair_signal`), the
Shannon capacity (:func:`capacity`) and the counted links (:func:`count_links`). The kernels and the
exhaustive search's tables (``uavswarm.planners.exhaustive``) are built from these same functions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from uavswarm.physics.antenna import (
    OmniPattern,
    wrapped_angle_deg,
)
from uavswarm.physics.radio.config import LN2, RAD2DEG, RadioConfig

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

DB_TO_LN = math.log(10.0) / 10.0  # 10^(x/10) = exp(x * DB_TO_LN)


@dataclass(frozen=True)
class PairIndex:
    n: int
    a: torch.Tensor  # [P] first UAV of each unordered pair
    b: torch.Tensor  # [P] second UAV
    src: torch.Tensor  # [2P] transmitter of each directed row
    dst: torch.Tensor  # [2P] receiver of each directed row
    flat: torch.Tensor  # [2P] src * N + dst
    #: for each off-diagonal entry of the N x N matrix in row-major order, its directed row
    offdiag_rows: torch.Tensor  # [2P]


_PAIR_CACHE: dict[tuple[int, str], PairIndex] = {}


def pairs(n: int, device: torch.device) -> PairIndex:
    key = (n, str(device))
    if key not in _PAIR_CACHE:
        a, b = torch.triu_indices(n, n, offset=1)
        src, dst = torch.cat([a, b]), torch.cat([b, a])
        flat = src * n + dst
        offdiag = torch.argsort(flat)  # row-major (i, j) order of the directed rows
        to = dict(device=device)
        _PAIR_CACHE[key] = PairIndex(
            n, a.to(**to), b.to(**to), src.to(**to), dst.to(**to), flat.to(**to), offdiag.to(**to)
        )
    return _PAIR_CACHE[key]


# -- the building blocks shared with planners.exhaustive (its incremental grid search) -----------


def pair_list(n: int) -> tuple[tuple[int, int], ...]:
    """The unordered pairs (a, b), a < b, in the row order of :func:`pairs` (and of the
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
        self.to_bps = cfg.bandwidth_hz / LN2
        self.noise_mw = cfg.noise_mw()
        self.truncate = cfg.truncate_interference


def elevation(dx, dy, dz):
    """Elevation (degrees) of the vector (dx, dy, dz): 0 exactly when dz is 0."""
    return torch.atan2(dz, torch.sqrt(dx * dx + dy * dy)) * RAD2DEG


def off_axis(az, el, ax_az, ax_el):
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
    ang = torch.atan2(cross, ce * cd * ca + se * sa) * RAD2DEG
    return torch.where((e == 0) & (a == 0), flat, ang)


def jammer_lobes(xs, ys, jxs, jys, zs=None, jzs=None) -> list:
    """Each jammer's main-lobe bearing (degrees): toward the swarm's centroid; in 3-D (``zs``,
    ``jzs`` given) a pair (azimuth, elevation)."""
    n = len(xs)
    cx, cy = sum(xs) / n, sum(ys) / n
    if zs is None:
        return [torch.atan2(cy - jy, cx - jx) * RAD2DEG for jx, jy in zip(jxs, jys)]
    cz = sum(zs) / n
    return [
        (torch.atan2(cy - jy, cx - jx) * RAD2DEG, elevation(cx - jx, cy - jy, cz - jz))
        for jx, jy, jz in zip(jxs, jys, jzs)
    ]


def jammer_terms(bud: Budget, x, y, jxs, jys, lobes, shadow=None, z=None, jzs=None):
    """Per jammer k: the bearing jammer -> UAV (degrees), its elevation (3-D; None in the
    plane) and the power the UAV at (x, y[, z]) receives before its own antenna (dBm: path
    loss, the jammer's antenna gain, shadowing). Returns (bearings, elevations or None, powers)."""
    psis, els, p0s = [], [], []
    for k, (jx, jy) in enumerate(zip(jxs, jys)):
        ex, ey = x - jx, y - jy  # jammer -> UAV
        psis.append(torch.atan2(ey, ex) * RAD2DEG)
        d2 = ex * ex + ey * ey
        if z is None:
            g = bud.jam_pat.gain if bud.omni else bud.jam_pat.gain_db(wrapped_angle_deg(psis[k], lobes[k]))
        else:
            ez = z - jzs[k]
            els.append(elevation(ex, ey, ez))
            d2 = d2 + ez * ez
            g = bud.jam_pat.gain if bud.omni else bud.jam_pat.gain_db(off_axis(psis[k], els[k], *lobes[k]))
        p = torch.log10(torch.clamp_min(d2, bud.d0_sq)) * bud.slope + bud.jconst + g
        p0s.append(p if shadow is None else p - shadow[k])
    return psis, (els if z is not None else None), p0s


def strongest_null(psis, p0s, els=None):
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
    jammer) as :func:`jammer_lobes` gives them; ``shadow`` [J, ...] or None. Elementwise: every
    argument broadcasts. In 3-D (``z``, ``jzs``) a computed null points at the jammer in
    azimuth and elevation and is returned as (azimuth, elevation); a given ``null`` is an
    azimuth with a horizontal axis."""
    psis, els, p0s = jammer_terms(bud, x, y, jxs, jys, lobes, shadow, z, jzs)
    if null is None:
        null = strongest_null(psis, p0s, els)
    if els is None:
        rx = [p + bud.uav_pat.gain_db(wrapped_angle_deg(psi + 180.0, null)) for psi, p in zip(psis, p0s)]
    else:
        n_az, n_el = null if isinstance(null, tuple) else (null, None)
        rx = [p + bud.uav_pat.gain_db(off_axis(psi + 180.0, -el, n_az, n_el)) for psi, el, p in zip(psis, els, p0s)]
    i_dbm = rx[0] if len(rx) == 1 else torch.log10(sum(torch.exp(p * DB_TO_LN) for p in rx)) * 10.0  # mW sum
    return null, *with_noise(bud, i_dbm)


def with_noise(bud: Budget, i_dbm):
    """(the interference in dBm, truncated in the released preset; interference plus noise in dB)."""
    if bud.truncate:
        i_dbm = torch.trunc(i_dbm)
    return i_dbm, torch.log10(torch.exp(i_dbm * DB_TO_LN) + bud.noise_mw) * 10.0


def pair_signal(bud: Budget, xa, ya, xb, yb, th_a, th_b, za=None, zb=None):
    """Received UAV power (dBm) of the pair a -> b, before shadowing (symmetric: the same b -> a).
    In 3-D (``za``, ``zb``) the nulls may be (azimuth, elevation) pairs."""
    dx, dy = xb - xa, yb - ya  # a -> b
    phi = torch.atan2(dy, dx) * RAD2DEG
    if za is None:
        s = torch.log10(torch.clamp_min(dx * dx + dy * dy, bud.d0_sq)) * bud.slope + bud.const
        return (
            s
            + bud.uav_pat.gain_db(wrapped_angle_deg(phi, th_a))
            + bud.uav_pat.gain_db(wrapped_angle_deg(phi + 180.0, th_b))
        )
    dz = zb - za
    e = elevation(dx, dy, dz)
    s = torch.log10(torch.clamp_min(dx * dx + dy * dy + dz * dz, bud.d0_sq)) * bud.slope + bud.const
    (a_az, a_el), (b_az, b_el) = (t if isinstance(t, tuple) else (t, None) for t in (th_a, th_b))
    return (
        s
        + bud.uav_pat.gain_db(off_axis(phi, e, a_az, a_el))
        + bud.uav_pat.gain_db(off_axis(phi + 180.0, -e, b_az, b_el))
    )


def capacity(bud: Budget, sig, noise_in):
    """Shannon capacity (bit/s) of a link with received power ``sig`` and interference plus noise ``noise_in`` (dB)."""
    return torch.nn.functional.softplus((sig - noise_in) * DB_TO_LN, threshold=30.0) * bud.to_bps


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
