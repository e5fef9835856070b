"""uavswarm.physics.geometry.repair: the collision repair (the safety layer): pairs closer than the
minimum separation pushed apart inside the cell, then a blend toward the formation plan."""

from __future__ import annotations

import torch

from uavswarm.physics.geometry.cells import DEFAULT_MIN_SEPARATION_M, Cell
from uavswarm.physics.geometry.collisions import (
    GATHER_PAIRS_ABOVE,
    check_collisions,
    check_rule,
    pair_index,
    squared_norm,
)
from uavswarm.physics.geometry.motion import interpolate, keep_formation

#: the version of :func:`repair_finals` per collision rule, bumped when the repair of that rule
#: changes (rule 3's 2: the push-apart at the paths' closest approach); a policy trained inside the
#: safety layer is fingerprinted with it (``workflows.algorithms.ppo.policy_key``)
REPAIR_VERSION: dict[int, int] = {1: 1, 2: 1, 3: 2}


def _pair_sum(push: torch.Tensor, a, b, n: int) -> torch.Tensor:
    """Per point [..., N], the sum of the pairs' pushes [..., P]: +push at b, -push at a."""
    out = push.new_zeros((*push.shape[:-1], n))
    return out.index_add_(-1, b, push).index_add_(-1, a, -push)


def push_apart(f, a, b, sep: float, box, iterations: int, coincident: torch.Tensor, starts=None, min_tau: float = 0.1):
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
    # (past GATHER_PAIRS_ABOVE UAVs, two gathers: the products cost N P per swarm, the gathers P; the
    # same one subtraction per pair either way)
    n, p, d = f.shape[-2], a.numel(), f.shape[-1]
    if n > GATHER_PAIRS_ABOVE:

        def diff(x):
            return x.index_select(-1, b) - x.index_select(-1, a)
    else:
        m = torch.zeros(n, p, dtype=f.dtype, device=f.device)
        m[b, torch.arange(p, device=f.device)] = 1.0
        m[a, torch.arange(p, device=f.device)] = -1.0

        def diff(x):
            return x @ m

    lead = f.shape[:-2]
    xs = [f[..., c].reshape(-1, n) for c in range(d)]  # [B, N]: the swarms flattened
    if starts is not None:
        r0_all = [diff(starts[..., c].contiguous()).expand(*lead, p).reshape(-1, p) for c in range(d)]
    split = [coincident[:, 0].to(f.dtype), coincident[:, 1].to(f.dtype)] + [
        torch.zeros_like(coincident[:, 0], dtype=f.dtype)
    ] * (d - 2)
    # after the first round every swarm is in the box, and a round moves a swarm with no short pair
    # by zero: from then on the rounds may work on the swarms still short only (bit for bit the same)
    live = None  # the rows still worked on; None: all
    for _ in range(iterations):
        cur = xs if live is None else [x.index_select(0, live) for x in xs]
        r = [diff(x) for x in cur]
        if starts is not None:  # the pair where its paths come closest
            r0 = r0_all if live is None else [rc.index_select(0, live) for rc in r0_all]
            v = [rc - r0c for rc, r0c in zip(r, r0)]
            vv = squared_norm(v)
            tau = (-sum(r0c * vc for r0c, vc in zip(r0, v)) / vv.clamp_min(1e-12)).clamp(0.0, 1.0)
            r = [r0c + tau * vc for r0c, vc in zip(r0, v)]
        dist = torch.linalg.vector_norm(torch.stack(r, -1), dim=-1)  # (bit for bit the earlier repair's)
        short = torch.clamp_min(sep - dist, 0.0)
        still = (short > 0).any(-1)
        if not bool(still.any()):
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
        moved = [
            (x + _pair_sum(torch.where(far, rc / dc, ac) * k, a, b, n)).clamp(lo, hi)
            for x, rc, ac, lo, hi in zip(cur, r, across, box[0], box[1])
        ]
        if live is None:
            xs = moved
        else:
            for x, m_ in zip(xs, moved):
                x.index_copy_(0, live, m_)
        if 4 * int(still.sum()) <= 3 * still.numel():  # narrowed once a quarter has settled
            keep = still.nonzero().squeeze(-1)
            live = keep if live is None else live.index_select(0, keep)
    xs = [x.view(*lead, n) for x in xs]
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
    2. Rule 3: push apart along the paths (:func:`push_apart`): every pair whose straight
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
    a, b = pair_index(n, f.device)
    sep = min_separation * (1.0 + margin)
    # a fixed split direction per pair, for coincident UAVs
    ang = torch.arange(a.numel(), dtype=f.dtype, device=f.device) * 2.399963  # golden angle
    split = torch.stack([torch.cos(ang), torch.sin(ang)], -1)
    f = push_apart(f, a, b, sep, box, iterations, split)  # 1. at the finals
    if rule == 3:  # 2. at the closest approach of each pair's straight paths
        f = push_apart(f, a, b, sep, box, iterations, split, starts=starts.to(f.dtype))
    if blend_steps == 0:
        return f

    def ok(cand, start):  # candidates [..., K, N, D] from starts [..., N, D] -> [..., K]
        traj = interpolate(start.unsqueeze(-3).to(cand.dtype), cand, timeslots)
        return ~check_collisions(traj, rule, min_separation, continuous=continuous).violated

    bad = ~ok(f.unsqueeze(-3), starts)[..., 0]
    if not bool(bad.any()):
        return f
    # the fallback's grid for the plans that still break the rule only (the others keep their
    # finals, the grid's first candidate): each plan is judged on its own, so bit for bit alike
    lead = f.shape[:-2]
    flat_f, flat_s = f.reshape(-1, n, dims), starts.to(f.dtype).expand(*lead, n, dims).reshape(-1, n, dims)
    rows = bad.reshape(-1).nonzero().squeeze(-1)
    kept = keep_formation(
        flat_s[rows], cell, cell.x_max - cell.x_min if corridor_shift is None else corridor_shift, altitude_m
    )
    lam = torch.linspace(1.0, 0.0, blend_steps + 1, dtype=f.dtype, device=f.device).view(-1, 1, 1)
    cands = lam * flat_f[rows].unsqueeze(-3) + (1.0 - lam) * kept.unsqueeze(-3)  # [B, K, N, D]
    good = ok(cands, flat_s[rows])
    first = torch.where(
        good.any(-1), good.to(torch.int64).argmax(-1), torch.full_like(good[..., 0], blend_steps, dtype=torch.int64)
    )
    out = flat_f.clone()
    out[rows] = cands.gather(-3, first[:, None, None, None].expand(-1, 1, n, dims)).squeeze(-3)
    return out.view(f.shape)
