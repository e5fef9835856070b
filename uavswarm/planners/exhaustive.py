"""uavswarm.planners.exhaustive: the exact optimum of the one-epoch problem on the discrete target grid.

The optimum over the K^N plans (finals on the n x n target grid: 16^4 = 65,536 for the paper's 4
UAVs), feasibility first as the GA ranks (``Score.rank_key``), is returned. It is the yardstick of
the discrete planners and a teacher of the discrete data sets
(``DatasetSpec(planner={"kind": "exhaustive"})``).

It does not call the radio kernel once per plan. With linear trajectories and the nulls at the
jammer, everything a link needs at a timeslot depends on few things:

- the received UAV power of the pair (a, b) depends only on the two UAVs' cells (and the
  starts): a table ``[P, K, K, T]`` (P unordered pairs, T scored timeslots);
- the interference plus noise at UAV j depends on j's cell and, for the directional jammer of
  the standard preset whose main lobe points at the swarm's centroid, on the centroid; on a
  lattice grid the centroid of a plan is fixed by the sums of the UAVs' grid indices, so a table
  ``[N, K, C, T]`` with C = (N (n - 1) + 1)^2 centroids (169 for the paper) holds it (C = 1 for an
  omnidirectional jammer);
- the collision rules are pairwise: a table ``[P, K, K]`` of each pair's shortfall.

Those tables are computed with the kernel's own link-budget functions (``radio.jammer_at``,
``radio.pair_signal``, ``radio.capacity``, ``radio.count_links``: one set of formulas), and a plan
then costs only gathers, 2P capacities and the routed-link count.

Most plans are not even scored: a branch and bound over the last UAV's cell
(:func:`exhaustive_discrete`) bounds every prefix (the other UAVs' cells) and every plan from
the same tables (:func:`_bounds`: C_avg by the largest capacity, C_min by each UAV's best link,
the interference by its least over the centroids) and scores exactly only the plans that may
still win, best bounds first: under 2 % of them on the paper's scenes. It returns the plan that
scoring every plan in index order keeps, bit for bit (:func:`every_plan_keys` is that reference;
``benchmarks/exhaustive.py`` times the two). The winner is re-scored by the kernel
(:func:`uavswarm.problems.epoch.score_trajectories`), so the returned score is the kernel's.
Tested against scoring every plan with the kernel (``tests/test_exhaustive.py``).

Scenes that are one another with the UAVs numbered otherwise (a test set's orderings) are searched
once and the optimum renumbered (:func:`relabellings`). The search grows as K^N: it refuses by
name beyond ``MAX_PLANS`` plans (e.g. 8 UAVs on a 4 x 4 grid).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import torch

from uavswarm import threads
from uavswarm.physics.antenna import ArrayAntenna
from uavswarm.physics.geometry import SPEED_RTOL, check_collisions, interpolate
from uavswarm.physics.radio import Budget, capacity, count_links, fitness_of, jammer_at, pair_list, pair_signal
from uavswarm.planners.solution import make_solution
from uavswarm.problems.epoch import EpochProblem, start_metrics
from uavswarm.problems.worlds import canonical_order

__all__ = [
    "ExhaustiveConfig",
    "every_plan_keys",
    "exhaustive_discrete",
    "MAX_PLANS",
    "plan_count",
    "relabellings",
    "relabelled",
]

#: the largest search this module accepts (16^5 plans)
MAX_PLANS = 16**5


@dataclass(frozen=True)
class ExhaustiveConfig:
    """The exhaustive search as a planner (a teacher of the data sets, ``algo=exhaustive``). It
    has no settings: its result is the exact optimum whatever the batch sizes."""


def plan_count(problem: EpochProblem) -> int:
    """K^N: the number of plans on the problem's target grid."""
    return (problem.geometry.grid_n**2) ** problem.n_uavs


def _tables(problem: EpochProblem, dtype, device):
    """The per-pair signal, per-UAV interference and per-pair collision tables of S problems."""
    cfg, geo = problem.radio, problem.geometry
    bud = Budget(cfg)
    n, n_grid, t_all = problem.n_uavs, geo.grid_n, geo.timeslots
    cell = problem.target_cell
    grid = cell.grid(n_grid, dtype=dtype, device=device)  # [K, 2], x fastest
    k = grid.shape[0]
    starts = problem.starts.to(device, dtype)  # [S, N, 2]
    jam = problem.jammer.to(device, dtype)  # [S, 2]
    s_n = starts.shape[0]
    frac = torch.linspace(0.0, 1.0, t_all, dtype=dtype, device=device)[1:]  # the scored timeslots t = 1..T-1
    st = starts.view(s_n, n, 1, 1, 2)
    pos = st + frac.view(1, 1, 1, -1, 1) * (grid.view(1, 1, k, 1, 2) - st)  # [S, N, K, T', 2], as interpolate()
    x, y = pos[..., 0], pos[..., 1]
    jx, jy = jam[:, 0].view(s_n, 1, 1, 1, 1), jam[:, 1].view(s_n, 1, 1, 1, 1)

    # centroids: on the lattice grid the centroid of a plan at timeslot t is fixed by the sums of
    # its UAVs' x and y grid indices (0 .. N (n - 1) each)
    if bud.omni:
        lobes, n_c = None, 1
    else:
        span = n * (n_grid - 1) + 1
        step_x = (cell.x_max - cell.x_min) / (n_grid - 1)
        step_y = (cell.y_max - cell.y_min) / (n_grid - 1)
        sums = torch.arange(span, dtype=dtype, device=device)
        f = frac.view(1, 1, -1)
        sx = starts[..., 0].sum(-1).view(s_n, 1, 1)
        sy = starts[..., 1].sum(-1).view(s_n, 1, 1)
        cx = (sx * (1 - f) + f * (n * cell.x_min + step_x * sums.view(1, -1, 1))) / n  # [S, span, T']
        cy = (sy * (1 - f) + f * (n * cell.y_min + step_y * sums.view(1, -1, 1))) / n
        cxx = cx.unsqueeze(2).expand(s_n, span, span, -1).reshape(s_n, span * span, -1)  # centroid index ix * span + iy
        cyy = cy.unsqueeze(1).expand(s_n, span, span, -1).reshape(s_n, span * span, -1)
        jxl, jyl = jam[:, 0].view(s_n, 1, 1), jam[:, 1].view(s_n, 1, 1)
        lobes = [(torch.atan2(cyy - jyl, cxx - jxl) * (180.0 / math.pi)).unsqueeze(1).unsqueeze(1)]  # [S, 1, 1, C, T']
        n_c = span * span
    null, _, in_db = jammer_at(bud, x.unsqueeze(3), y.unsqueeze(3), None, [jx], [jy], lobes)
    in_db = in_db.expand(s_n, n, k, n_c, t_all - 1)  # [S, N, K, C, T']
    null = null.squeeze(3)  # [S, N, K, T']

    pairs = pair_list(n)
    sig = torch.stack(
        [
            pair_signal(
                bud,
                x[:, a].unsqueeze(2),
                y[:, a].unsqueeze(2),
                x[:, b].unsqueeze(1),
                y[:, b].unsqueeze(1),
                null[:, a].unsqueeze(2),
                null[:, b].unsqueeze(1),
            )
            for a, b in pairs
        ],
        1,
    )  # [S, P, K, K, T']

    # collisions per pair: the two UAVs' trajectories [S, K, K, T, 2, 2] checked as a 2-UAV swarm
    viol = short = None
    if problem.rule != 1:
        fin = grid.view(1, k, 1, 2)
        rows_v, rows_s = [], []
        for a, b in pairs:
            ta = interpolate(
                starts[:, a].view(s_n, 1, 1, 1, 2).expand(s_n, k, k, 1, 2),
                fin.view(1, k, 1, 1, 2).expand(s_n, k, k, 1, 2),
                t_all,
            )
            tb = interpolate(
                starts[:, b].view(s_n, 1, 1, 1, 2).expand(s_n, k, k, 1, 2),
                fin.view(1, 1, k, 1, 2).expand(s_n, k, k, 1, 2),
                t_all,
            )
            traj = torch.cat([ta, tb], -2)  # [S, K, K, T, 2, 2]
            if problem.rule == 3 and problem.continuous_rule3:
                traj = traj[..., [0, -1], :, :]  # linear motion: one segment start -> final (score_trajectories)
            rep = check_collisions(
                traj, problem.rule, cfg.min_separation_m, continuous=problem.continuous_rule3, validate=False
            )
            rows_v.append(rep.violated)
            rows_s.append(rep.shortfall().to(dtype))
        viol, short = torch.stack(rows_v, 1), torch.stack(rows_s, 1)  # [S, P, K, K]
    # the speed limit: a grid cell farther from a UAV's start than one epoch's reach breaks it
    # (under every rule), by the distance beyond the reach (the scorer's summed step excess)
    dist = torch.linalg.vector_norm(grid.view(1, 1, k, 2) - starts.view(s_n, -1, 1, 2), dim=-1)  # [S, N, K]
    reach = problem.geometry.max_displacement_m
    far = dist > reach * (1.0 + SPEED_RTOL)
    reach_tables = (far, (dist - reach).clamp_min(0.0).to(dtype)) if bool(far.any()) else None
    return bud, grid, sig, in_db, viol, short, reach_tables


def relabellings(problem: EpochProblem) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The scenes that are one another with the UAVs numbered otherwise (same jammer, the same
    starts as a set: the test sets' 24 orderings of each scene). Returns ``first`` [U], the index
    of each distinct scene's first occurrence; ``order`` [S, N], each scene's UAVs sorted by
    their start (x, then y: the canonical numbering, ``order[s, i]`` the UAV of rank i);
    ``rep_of`` [S], the row of ``first`` each scene is a relabelling of. The problem's models
    treat the UAVs alike (the kernel, the collision rules and the speed limit), so a relabelled
    scene's optimum is the relabelled optimum."""
    starts = problem.starts
    s_n = starts.shape[0]
    order = canonical_order(starts)  # [S, N]
    canon = starts.gather(1, order.unsqueeze(-1).expand_as(starts)).reshape(s_n, -1)
    key = torch.cat([canon, problem.jammer.reshape(s_n, -1).to(canon.dtype)], dim=1)
    _, rep_of = torch.unique(key, dim=0, return_inverse=True)
    n_u = int(rep_of.max()) + 1 if s_n else 0
    idx = torch.arange(s_n, device=starts.device)
    first_of = torch.full((n_u,), s_n, dtype=torch.long, device=starts.device).scatter_reduce(
        0, rep_of, idx, reduce="amin"
    )
    # number the distinct scenes by first occurrence, so a set without relabellings keeps its order
    rank = torch.empty_like(first_of)
    rank[torch.argsort(first_of)] = torch.arange(n_u, device=starts.device)
    return first_of.sort().values, order, rank[rep_of]


def relabelled(plans: torch.Tensor, first: torch.Tensor, order: torch.Tensor, rep_of: torch.Tensor) -> torch.Tensor:
    """The plans of the distinct scenes, [U, ..., N, D] (each in the numbering of its ``first``
    row), given to every scene, [S, ..., N, D], renumbered (``first, order, rep_of`` from
    :func:`relabellings`): a UAV gets the plan of the UAV of its rank in its representative."""
    u, n = plans.shape[0], plans.shape[-2]
    ones = (1,) * (plans.dim() - 3)
    canon = plans.gather(-2, order[first].view(u, *ones, n, 1).expand_as(plans))  # the UAVs by rank
    rank = torch.argsort(order, dim=1)  # [S, N]: each UAV's rank in its row
    out = canon[rep_of]
    return out.gather(-2, rank.view(order.shape[0], *ones, n, 1).expand_as(out))


def _centroid_index(digits: torch.Tensor, n_grid: int, n: int) -> torch.Tensor:
    span = n * (n_grid - 1) + 1
    return (digits % n_grid).sum(-1) * span + (digits // n_grid).sum(-1)


#: the relative margin by which a bound must fall short of the incumbent before it prunes: it
#: covers the float rounding in which the bound and the exact key are computed differently
BOUND_MARGIN = 1e-4
#: plans of each scene scored first in a round, those of the best bounds
FIRST_SCORED = 32


def _plan_keys(problem, tables, f0, sidx, d, dtype):
    """The exact rank key [A, B] of the plans ``d`` [A, B, N] (cell digits) of the scenes ``sidx``
    [A] of a group: the kernel's link budget from the tables, feasibility first, as the GA ranks
    (``Score.rank_key``: a feasible plan's mean F, an infeasible one's -1 - its summed shortfall)."""
    bud, _, sig, in_db, _, _, _ = tables
    n, t_all = problem.n_uavs, problem.geometry.timeslots
    n_grid = problem.geometry.grid_n
    s = sidx.view(-1, 1)
    c = _centroid_index(d, n_grid, n) if in_db.shape[3] > 1 else torch.zeros_like(d[..., 0])
    noise = [in_db[:, j][s, d[..., j], c] for j in range(n)]  # [A, B, T'] each
    cap = {}
    pairs = pair_list(n)
    for r, (a, b) in enumerate(pairs):
        s_ab = sig[:, r][s, d[..., a], d[..., b]]
        cap[(a, b)] = capacity(bud, s_ab, noise[b] if bud.at_rx else noise[a])
        cap[(b, a)] = capacity(bud, s_ab, noise[a] if bud.at_rx else noise[b])
    _, c_avg, c_min = count_links(cap, n, problem.links == "routed", dtype)
    key = (f0[sidx].view(-1, 1) + fitness_of(c_avg, c_min, problem.radio).sum(-1)) / t_all  # [A, B]
    return _rule_breaks(problem, tables, s, d, key)


def _rule_breaks(problem, tables, s, d, key):
    """``key`` [A, B] where the cells ``d`` [A, B, m] of UAVs 0 .. m-1 (of the scenes ``s`` [A, 1])
    keep the collision rule and the speed limit among themselves; -1 minus their summed shortfall
    where they break either (``Score.rank_key``'s infeasible key; m < N: what the placed UAVs
    already break, which every plan completing them breaks too)."""
    _, _, _, _, viol, short, reach_tables = tables
    if viol is None and reach_tables is None:
        return key
    m = d.shape[-1]
    bad = torch.zeros_like(key, dtype=torch.bool)
    miss = torch.zeros_like(key)
    if viol is not None:
        for r, (a, b) in enumerate(pair_list(problem.n_uavs)):
            if b < m:
                bad |= viol[:, r][s, d[..., a], d[..., b]]
                miss += short[:, r][s, d[..., a], d[..., b]]
    if reach_tables is not None:
        far, excess = reach_tables
        for j in range(m):
            bad |= far[:, j][s, d[..., j]]
            miss += excess[:, j][s, d[..., j]]
    return torch.where(bad, -1.0 - miss, key)


def every_plan_keys(problem: EpochProblem, *, dtype=torch.float32, elements: int = 1 << 17):
    """Scoring every plan, no bound: (digits [K^N, N], the cells of each plan, UAV 0's the most
    significant; keys [S, K^N], each plan's exact rank key from the search's tables). The
    reference that the tests and ``benchmarks/exhaustive.py`` check the search against: its
    optimum is ``keys.max(dim=1)``, first index among equal keys. Holds S x K^N keys."""
    threads.ensure()
    device = problem.starts.device
    n, k = problem.n_uavs, problem.geometry.grid_n**2
    digits = (torch.arange(k**n, device=device).unsqueeze(-1) // k ** torch.arange(n - 1, -1, -1, device=device)) % k
    tables = _tables(problem, dtype, device)
    f0 = start_metrics(problem, dtype, device)[0].view(-1)
    every = torch.arange(problem.n_scenarios, device=device)
    batch = max(1, elements // max(1, problem.n_scenarios * (problem.geometry.timeslots - 1)))
    keys = [
        _plan_keys(problem, tables, f0, every, part.expand(problem.n_scenarios, -1, -1), dtype)
        for part in digits.split(batch)
    ]
    return digits, torch.cat(keys, 1)


def _link_bounds(problem, tables):
    """Per UAV pair, the larger and the smaller of its two directed capacities at every pair of
    cells and scored timeslot, under the least interference over every centroid (``mx``, ``pc``:
    [S, P, K, K, T']); and their best over the cells of the pair's second UAV that a feasible
    plan may give it (``mx_free``, ``pc_free``: [S, P, K, T'], for the prefixes of
    :func:`_bounds`)."""
    bud, _, sig, in_db, viol, _, reach_tables = tables
    k = problem.geometry.grid_n**2
    noise_lb = in_db.amin(3)  # [S, N, K, T']: a capacity grows as the interference falls
    rows_mx, rows_pc = [], []
    for r, (a, b) in enumerate(pair_list(problem.n_uavs)):
        na, nb = (noise_lb[:, b], noise_lb[:, a]) if bud.at_rx else (noise_lb[:, a], noise_lb[:, b])
        c_ab = capacity(bud, sig[:, r], na.unsqueeze(1))  # [S, K(a), K(b), T']: a -> b
        c_ba = capacity(bud, sig[:, r], nb.unsqueeze(2))  # b -> a
        rows_mx.append(torch.maximum(c_ab, c_ba))
        rows_pc.append(torch.minimum(c_ab, c_ba))
    mx, pc = torch.stack(rows_mx, 1), torch.stack(rows_pc, 1)
    # the second UAV's cells that no feasible plan gives it beside the first one's cell (the pair
    # collides, or the cell is beyond its reach): out of the best over its cells (capacities are
    # >= 0, so 0 leaves them out)
    unfit = viol
    if reach_tables is not None:
        far_b = torch.stack([reach_tables[0][:, b] for _, b in pair_list(problem.n_uavs)], 1).view(
            -1, len(rows_mx), 1, k
        )
        unfit = far_b.expand(-1, -1, k, -1) if unfit is None else unfit | far_b
    if unfit is not None:
        out = unfit.unsqueeze(-1)
        return mx, pc, mx.masked_fill(out, 0.0).amax(3), pc.masked_fill(out, 0.0).amax(3)
    return mx, pc, mx.amax(3), pc.amax(3)


def _bounds(problem, tables, links, f0, sidx, d, dtype):
    """An upper bound [A, B] of the rank key of every plan that completes the cells ``d``
    [A, B, m] of UAVs 0 .. m-1 in the scenes ``sidx`` [A] of a group (m = N: the plans
    themselves; m = N - 1: a prefix, the last UAV's cell free). ``links``: :func:`_link_bounds`.

    - C_avg is a mean of directed capacities, so it is at most the largest of them;
    - C_min is at most min over the UAVs j of max over j's partners x of min(c_jx, c_xj): the used
      links reach every UAV (j's cheapest outgoing link is a shortest path), and C_min is the
      smallest of the used links' two directions;
    - the directional jammer's interference is at least its least over every centroid;
    - a free UAV's links are bounded by their best over the cells a feasible plan may give it;
    - F = C_avg^alpha C_min^beta grows with both for alpha, beta >= 0 (otherwise no bound: +inf);
    - cells that already break a collision rule or the speed limit bound the key by -1 minus the
      shortfall they have (every plan that completes them is infeasible, and shortfalls only add
      up); otherwise the bound of the feasible plans is >= 0 > -1, the infeasible plans' bound."""
    cfg = problem.radio
    t_all, m = problem.geometry.timeslots, d.shape[-1]
    if cfg.alpha < 0 or cfg.beta < 0:
        return torch.full(d.shape[:-1], math.inf, dtype=dtype, device=d.device)
    mx, pc, mx_free, pc_free = links
    s = sidx.view(-1, 1)
    maxcap = None
    best_inc = [None] * problem.n_uavs  # per UAV: the largest min(c_jx, c_xj) over its partners x
    for r, (a, b) in enumerate(pair_list(problem.n_uavs)):
        if b < m:
            top, low = mx[:, r][s, d[..., a], d[..., b]], pc[:, r][s, d[..., a], d[..., b]]  # [A, B, T']
        else:
            top, low = mx_free[:, r][s, d[..., a]], pc_free[:, r][s, d[..., a]]
        maxcap = top if maxcap is None else torch.maximum(maxcap, top)
        for j in (a, b):
            best_inc[j] = low if best_inc[j] is None else torch.maximum(best_inc[j], low)
    c_min = best_inc[0]
    for low in best_inc[1:]:
        c_min = torch.minimum(c_min, low)
    bound = (f0[sidx].view(-1, 1) + fitness_of(maxcap, c_min, cfg).sum(-1)) / t_all  # [A, B]
    return _rule_breaks(problem, tables, s, d, bound)


def _keep_best(best_key, best, scene, plan, key, total):
    """Each scene's best (key, plan) after these exactly scored plans: the larger key, and among
    equal keys the smaller plan index (the order in which scoring every plan would find them)."""
    kmax = torch.full_like(best_key, -math.inf).scatter_reduce(0, scene, key, "amax")
    first_max = torch.full_like(best, total).scatter_reduce(
        0, scene, torch.where(key == kmax[scene], plan, total), "amin"
    )
    better = (kmax > best_key) | ((kmax == best_key) & (first_max < best))
    return torch.where(better, kmax, best_key), torch.where(better, first_max, best)


def exhaustive_discrete(
    problem: EpochProblem, cfg: ExhaustiveConfig = ExhaustiveConfig(), *, dtype=torch.float32, elements: int = 1 << 17
):
    """The exact optimum over the target grid for each of the S problems (an ``EpochSolution``:
    finals, trajectory, nulls at the jammer, the kernel's score of the winner). Feasibility first
    (under rules 2-3 a feasible plan always beats an infeasible one, and infeasible ones rank by
    the smaller summed shortfall); among equal keys, the plan of the smallest index (UAV 0's cell
    the most significant digit).

    A branch and bound over the last UAV's cell: every prefix (the cells of UAVs 0 .. N-2) gets an
    upper bound of its plans' keys (:func:`_bounds`); the prefixes are searched in the order of
    their bounds, and of their plans only those whose own bound may still beat the best key found
    (by ``BOUND_MARGIN``) are scored exactly, until the next prefix's bound is below it. That is
    the same optimum as scoring every plan, and it scores a few percent of them. Batched over
    scenes and plans; ``elements``: the working size of a batch
    (scenes x plans x timeslots per tensor)."""

    if not isinstance(cfg, ExhaustiveConfig):
        raise TypeError(f"cfg must be an ExhaustiveConfig, got {type(cfg).__name__}")
    if isinstance(problem.radio.uav_antenna, ArrayAntenna):
        raise ValueError(
            "the exhaustive search's tables hold one gain per UAV pair and cell; an ArrayAntenna's gains "
            "follow each link's weights: use algo=ga or algo=cmaes"
        )
    if not problem.paper_jammer:
        raise ValueError(
            f"the exhaustive search's tables assume one static jammer; this problem has "
            f"{problem.n_jammers} jammer(s) with motion {getattr(problem.jammer_motion, 'name', 'static')!r}: "
            "use algo=ga or algo=cmaes"
        )
    total = plan_count(problem)
    if total > MAX_PLANS:
        raise ValueError(
            f"the exhaustive search over {problem.geometry.grid_n}^2 grid cells for {problem.n_uavs} UAVs "
            f"has {total:.3g} plans, more than MAX_PLANS = {MAX_PLANS:.3g}: it does not scale to this "
            "swarm; use a planner (algo=ga or algo=cmaes)"
        )
    if isinstance(elements, bool) or not isinstance(elements, int) or elements < 1024:
        raise ValueError(f"elements must be an int >= 1024, got {elements!r}")
    if problem.radio.shadowing_sigma_db > 0:
        raise ValueError(
            f"the exhaustive search scores without shadowing; radio.shadowing_sigma_db = "
            f"{problem.radio.shadowing_sigma_db} must be 0"
        )
    t0 = time.perf_counter()
    threads.ensure()
    device = problem.starts.device
    n, n_grid, t_all = problem.n_uavs, problem.geometry.grid_n, problem.geometry.timeslots
    k = n_grid * n_grid
    q_all = k ** (n - 1)
    base = k ** torch.arange(n - 1, -1, -1, device=device)
    cells = torch.arange(k, device=device)
    # a scene that is another one with its UAVs numbered otherwise (the test sets' orderings) has
    # that one's optimum, renumbered: only the first of each is searched
    first, order, rep_of = relabellings(problem)
    searched = problem.subset(first)
    s_all = searched.n_scenarios
    # scenes per group: the prefix bounds [S, Q, T'] of a group fit a few working batches
    group = max(1, min(s_all, 4 * elements // (q_all * (t_all - 1))))
    best_idx = torch.zeros(s_all, dtype=torch.long, device=device)
    for g0 in range(0, s_all, group):
        sub = searched.subset(slice(g0, min(s_all, g0 + group)))
        s_n = sub.n_scenarios
        tables = _tables(sub, dtype, device)
        f0, _, _ = start_metrics(sub, dtype, device)
        f0 = f0.view(s_n)
        links = _link_bounds(sub, tables)
        every = torch.arange(s_n, device=device)
        prefixes = ((torch.arange(q_all, device=device).unsqueeze(-1) // base[1:]) % k).expand(s_n, -1, -1)
        bound = _bounds(sub, tables, links, f0, every, prefixes, dtype)  # [S, Q]
        bound, rank = bound.sort(dim=1, descending=True, stable=True)
        reach = bound + bound.abs() * BOUND_MARGIN
        best_key = torch.full((s_n,), -math.inf, dtype=dtype, device=device)
        best = torch.full((s_n,), total, dtype=torch.long, device=device)
        per_round = max(1, elements // (s_n * k * (t_all - 1)))  # prefixes per scene and round
        for pos in range(0, q_all, per_round):
            threads.rebalance()
            live = torch.nonzero(reach[:, pos] >= best_key).squeeze(-1)  # scenes whose next bound may still win
            if live.numel() == 0:
                break
            q = rank[live, pos : pos + per_round]  # [A, m]
            idx = (q.unsqueeze(-1) * k + cells).reshape(live.numel(), -1)  # [A, m K] plans
            d = (idx.unsqueeze(-1) // base) % k  # [A, B, N]
            ub = _bounds(sub, tables, links, f0, live, d, dtype)
            ub = ub + ub.abs() * BOUND_MARGIN
            # each scene's plans of the best bounds first: the keys they score prune the others
            top = ub.topk(min(FIRST_SCORED, ub.shape[1]), dim=1).indices
            for first_pass in (True, False):
                if first_pass:
                    row, col = torch.nonzero(ub.gather(1, top) >= best_key[live].unsqueeze(1), as_tuple=True)
                    col = top[row, col]
                else:  # the others, pruned by the keys just scored
                    rest = ub.scatter(1, top, -math.inf)
                    row, col = torch.nonzero(rest >= best_key[live].unsqueeze(1), as_tuple=True)
                if row.numel() == 0:
                    continue
                scene, plan = live[row], idx[row, col]  # the plans that may still win, scored exactly
                key = _plan_keys(sub, tables, f0, scene, d[row, col].unsqueeze(1), dtype).squeeze(1)
                best_key, best = _keep_best(best_key, best, scene, plan, key, total)
        best_idx[g0 : g0 + s_n] = best
    found = (best_idx.unsqueeze(-1) // base) % k  # [U, N], the searched scenes' UAVs
    # scene s's UAV order[s, i] takes the cell of its first relabelling's UAV order[first, i]
    by_rank = found.gather(1, order[first])  # [U, N]: the cell of each canonical rank
    digits = torch.empty((problem.n_scenarios, n), dtype=torch.long, device=device)
    digits.scatter_(1, order, by_rank[rep_of])
    grid = problem.target_cell.grid(n_grid, dtype=dtype, device=device)
    traj = interpolate(problem.starts.to(dtype), grid[digits], t_all)
    return make_solution(problem, traj, "exhaustive", t0)


def plan_epoch(problem: EpochProblem, cfg: ExhaustiveConfig, *, generator=None, discrete: bool = True, dtype):
    """The planner table's entry (``optimize.plan_epoch``): :func:`exhaustive_discrete`, the exact
    optimum on the target grid, for any starts (``discrete`` either way: its plans are grid plans;
    it draws nothing, so ``generator`` is unused)."""
    return exhaustive_discrete(problem, cfg, dtype=dtype)
