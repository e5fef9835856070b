"""uavswarm.planners.exhaustive: the exact optimum of the one-epoch problem on the discrete target grid.

Every one of the K^N plans (finals on the n x n target grid: 16^4 = 65,536 for the paper's 4 UAVs)
is scored, feasibility first as the GA ranks (``Score.rank_key``), and the best is returned. It is
the yardstick of the discrete planners and a teacher of the discrete data sets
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
``radio.pair_signal``, ``radio.capacity``, ``radio.count_links``: one set of formulas), and each
plan then costs only gathers, 2P capacities and the routed-link count. The winner is re-scored by
the kernel (:func:`uavswarm.problems.epoch.score_trajectories`), so the returned score is the kernel's.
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

__all__ = ["ExhaustiveConfig", "exhaustive_discrete", "MAX_PLANS", "plan_count", "relabellings"]

#: the largest search this module accepts (16^5 plans: about half a second per scene here)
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


def _centroid_index(digits: torch.Tensor, n_grid: int, n: int) -> torch.Tensor:
    span = n * (n_grid - 1) + 1
    return (digits % n_grid).sum(-1) * span + (digits // n_grid).sum(-1)


def exhaustive_discrete(
    problem: EpochProblem, cfg: ExhaustiveConfig = ExhaustiveConfig(), *, dtype=torch.float32, elements: int = 1 << 17
):
    """The exact optimum over the target grid for each of the S problems (an ``EpochSolution``:
    finals, trajectory, nulls at the jammer, the kernel's score of the winner). Batched over
    scenes and plans; feasibility first (under rules 2-3 a feasible plan always beats an
    infeasible one, and infeasible ones rank by the smaller summed shortfall). ``elements``: the
    working size of a batch (scenes x plans x timeslots per tensor; about 40 such tensors live at
    once); 2^17 was the fastest here."""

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
    base = k ** torch.arange(n - 1, -1, -1, device=device)
    # a scene that is another one with its UAVs numbered otherwise (the test sets' orderings) has
    # that one's optimum, renumbered: only the first of each is searched
    first, order, rep_of = relabellings(problem)
    searched = problem.subset(first)
    s_all = searched.n_scenarios
    pairs = pair_list(n)
    routed = problem.links == "routed"
    # scenes per group: the tables of a group are small; the per-plan batch gets what is left
    group = max(1, min(s_all, elements // (1 << 12) // (t_all - 1)))
    best_idx = torch.zeros(s_all, dtype=torch.long, device=device)
    for g0 in range(0, s_all, group):
        sub = searched.subset(slice(g0, min(s_all, g0 + group)))
        s_n = sub.n_scenarios
        bud, grid, sig, in_db, viol, short, reach_tables = _tables(sub, dtype, device)
        f0, _, _ = start_metrics(sub, dtype, device)
        f0 = f0.view(s_n, 1)
        batch = max(1, elements // (s_n * (t_all - 1)))
        best_key = torch.full((s_n,), -math.inf, dtype=dtype, device=device)
        best = torch.zeros(s_n, dtype=torch.long, device=device)
        for lo in range(0, total, batch):
            threads.rebalance()
            idx = torch.arange(lo, min(total, lo + batch), device=device)
            d = (idx.unsqueeze(-1) // base) % k  # [B, N]
            c = _centroid_index(d, n_grid, n) if in_db.shape[3] > 1 else torch.zeros_like(idx)
            noise = [in_db[:, j][:, d[:, j], c] for j in range(n)]  # [S, B, T'] each
            cap = {}
            for r, (a, b) in enumerate(pairs):
                s_ab = sig[:, r][:, d[:, a], d[:, b]]
                cap[(a, b)] = capacity(bud, s_ab, noise[b] if bud.at_rx else noise[a])
                cap[(b, a)] = capacity(bud, s_ab, noise[a] if bud.at_rx else noise[b])
            _, c_avg, c_min = count_links(cap, n, routed, dtype)
            key = (f0 + fitness_of(c_avg, c_min, problem.radio).sum(-1)) / t_all  # [S, B]
            if viol is not None or reach_tables is not None:
                bad = torch.zeros_like(key, dtype=torch.bool)
                miss = torch.zeros_like(key)
                if viol is not None:
                    for r, (a, b) in enumerate(pairs):
                        bad |= viol[:, r][:, d[:, a], d[:, b]]
                        miss += short[:, r][:, d[:, a], d[:, b]]
                if reach_tables is not None:
                    far, excess = reach_tables
                    for j in range(n):
                        bad |= far[:, j][:, d[:, j]]
                        miss += excess[:, j][:, d[:, j]]
                key = torch.where(bad, -1.0 - miss, key)
            kmax, kidx = key.max(dim=1)
            better = kmax > best_key
            best_key = torch.where(better, kmax, best_key)
            best = torch.where(better, idx[kidx], best)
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
