"""uavswarm.physics.geometry.collisions: the three collision rules (MODEL.md section 3), sampled at
the timeslots or continuous (the closest approach of linearly moving UAVs)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from uavswarm.physics.geometry.cells import DEFAULT_MIN_SEPARATION_M, RULES
from uavswarm.physics.radio import check_coordinates, pair_list

# ----------------------------------------------------------------------------------------------
# collisions


def pairwise_distances(points: torch.Tensor) -> torch.Tensor:
    """[..., N, 2] -> [..., N, N] Euclidean distances."""
    d = points.unsqueeze(-2) - points.unsqueeze(-3)
    return torch.linalg.vector_norm(d, dim=-1)


# Collision checks work on the P = N(N-1)/2 unordered pairs with x and y as separate contiguous
# tensors [..., T, N]: broadcasting over a trailing xy axis of size 2 is several times slower.


def pair_index(n: int, device) -> tuple[torch.Tensor, torch.Tensor]:
    a, b = torch.triu_indices(n, n, offset=1, device=device)
    return a, b


def _pair_diff_xy(points: torch.Tensor) -> tuple[torch.Tensor, ...]:
    """Pair differences of points [..., N, D] as (dx, dy[, dz]) [..., P] (pair p = (a, b), a < b,
    in the order of :func:`pair_index`: point b minus point a).

    Up to ``GATHER_PAIRS_ABOVE`` UAVs: one subtraction per pair and coordinate on the strided column
    views, then one stack, much faster than a batched matmul with the [N, P] incidence matrix (tiny
    GEMMs) or a gather. Beyond, the P column pairs make that loop slower than two gathers from
    each coordinate made contiguous (about 2x at N = 32 and 64). Either way each entry is the same
    one subtraction, bit for bit.
    """
    n = points.shape[-2]
    if n > GATHER_PAIRS_ABOVE:
        a, b = pair_index(n, points.device)
        out = []
        for c in range(points.shape[-1]):
            x = points[..., c].contiguous().view(-1, n)
            out.append((x.index_select(1, b) - x.index_select(1, a)).view(*points.shape[:-2], -1))
        return tuple(out)
    pairs = pair_list(n)
    out = []
    for c in range(points.shape[-1]):
        x = points[..., c]
        out.append(torch.stack([x[..., j] - x[..., i] for i, j in pairs], -1))
    return tuple(out)


#: the pair differences (:func:`_pair_diff_xy`, and the repair's ``push_apart``) are stacked from
#: column views (or incidence products) up to this many UAVs and gathered beyond (measured on 2
#: cores: the two cross between N = 12 and 16)
GATHER_PAIRS_ABOVE = 12


def squared_norm(d: tuple) -> torch.Tensor:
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
    a, b = pair_index(n, p0.device)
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
        a, b = pair_index(self.n_uavs, self.pair_rows.device)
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
    a, b = pair_index(n, traj.device)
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
        d2 = squared_norm(_pair_diff_xy(exact[..., -1, :, :]))
    else:
        d = _pair_diff_xy(exact)  # [..., T, P] per coordinate
        if continuous and traj.shape[-3] >= 2:
            d2 = _closest_sq(tuple(c[..., :-1, :] for c in d), tuple(c[..., 1:, :] for c in d)).amin(dim=-2)
        else:
            d2 = squared_norm(d).amin(dim=-2)
    limit = min_separation * (1.0 - rtol)
    violated = (d2 < limit * limit).any(dim=-1)
    rows = torch.sqrt(d2).to(out_dtype)
    return CollisionReport(rule, continuous, violated, rows, rows.amin(dim=-1), limit, n)
