"""uavswarm.planners.seeds: plans a search starts from, so that it never ends below them.

A continuous planner of one-epoch finals (``progressing``) starts from the formation-keeping plan.
``HybridConfig.seeds`` names more plans from :data:`SEEDS`. The search runs as without them; then
every seed is scored as the search scores its candidates (within the speed limit's reach,
through the repair where the planner has one), and on each scene where the best seed ranks
above the search's plan a short CMA-ES starts from it (``HybridConfig.seed_polish``). CMA-ES
scores its initial mean, so the plan returned is at least the best seed (feasibility first,
then fitness):

- ``grid``: the exact optimum with the finals on the target cell's grid
  (:func:`uavswarm.planners.exhaustive.exhaustive_discrete`; where that search applies: one static
  jammer, pattern antennas, the plane, at most ``MAX_PLANS`` plans; elsewhere it refuses by name);
- ``pileup``: every UAV at one grid point of the target cell, each of the K points a candidate
  (under rule 1 the grid optimum is such a pile-up; under rules 2-3 the repair spreads it into the
  tightest legal cluster around the point);
- ``rendezvous``: a group of UAVs that meet at a timeslot on the way, 1 mm apart on a line
  across the jammer's bearing, with finals that keep the rule (:func:`rendezvous`). Rule 2
  constrains only the finals, so paths may cross mid-epoch, and a timeslot whose links are all
  under a metre long (d0 under the standard preset; under ``radio=released`` distances have no
  floor) can carry an epoch's mean. A continuous search rarely hits such a plan: it is a thin
  set in the finals' space.
- ``chain``: every UAV on one straight line at a timeslot k, each as close to the next as the
  rule lets their finals be (:func:`chain`): under rule 3 the finals themselves, 20 m apart, a
  line across the cell; under rule 2 a line where the swarm passes at k, each pair's finals just
  20 m apart; under rule 1 a pile-up on a line. The best plans of both rules measured have this
  shape (docs/planners.md), which neither a random start nor a rendezvous (repaired) is near.

A seed is a function ``(problem, dtype, device, score) -> finals [S, M, N, D]`` (M candidates per
scene); ``score(sub_problem, finals [R, P, N, D]) -> rank keys [R, P]`` scores candidates as the
search scores its own, for a seed that searches.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable

import torch

from uavswarm.physics.geometry import keep_formation
from uavswarm.problems.epoch import EpochProblem

__all__ = ["SEEDS", "seed_plans", "check_seeds", "rendezvous", "meet", "meeting_finals", "chain", "chain_finals"]


def _grid(problem: EpochProblem, dtype, device, score=None) -> torch.Tensor:
    from uavswarm.planners.exhaustive import exhaustive_discrete

    return exhaustive_discrete(problem, dtype=dtype).finals.to(device, dtype).unsqueeze(1)


def _pileup(problem: EpochProblem, dtype, device, score=None) -> torch.Tensor:
    if problem.geometry.dims != 2:
        raise ValueError("the pileup seed puts the UAVs on the target cell's grid, a plane: 3-D plans have no pileup")
    grid = problem.target_cell.grid(problem.geometry.grid_n, dtype=dtype, device=device)  # [K, 2]
    s, n = problem.n_scenarios, problem.n_uavs
    return grid.view(1, -1, 1, 2).expand(s, -1, n, 2).contiguous()


#: the meeting point's search: a grid of RENDEZVOUS_GRID points per axis over each of two boxes,
#: for every (scene, group, timeslot); then, on the RENDEZVOUS_KEEP best of them per scene,
#: RENDEZVOUS_ROUNDS rounds of the 3 x 3 (3 x 3 x 3 in 3-D) pattern about the best point at half
#: the last spacing
RENDEZVOUS_GRID = 5
RENDEZVOUS_KEEP = 4
RENDEZVOUS_ROUNDS = 6
#: the spacing of a group's members where they meet (m). Two UAVs on one point have the
#: rounding's bearing, and so the rounding's antenna gains (the null pattern spans 40 dB): a plan
#: of exact meetings scores as the batch rounds it (2x apart, median, between a batch and the
#: plan alone under radio=released, rule 2). At 1 mm, 130 times float32's rounding of a position near
#: 100 m, the bearing is within 0.5 deg and the gains within 0.1 dB. Under the standard preset any
#: distance under d0 = 1 m counts as d0; under released a meeting's F grows as the gap shrinks
#: (no floor above 1e-6 m), and 1 mm is where this seed stops.
RENDEZVOUS_GAP_M = 1e-3
#: :func:`meet`'s chains: the line's directions, in degrees from across the first jammer's bearing
MEET_LINE_TURNS_DEG = (-10.0, -5.0, 0.0, 5.0, 10.0)


def rendezvous_groups(n: int) -> list[tuple[int, ...]]:
    """The groups a rendezvous may gather: every pair, every swarm less one UAV, and the whole
    swarm (for N = 4, every group of two or more; their number grows as N^2, not 2^N)."""
    sizes = sorted({size for size in (2, n - 1, n) if size >= 2})
    return [g for size in sizes for g in itertools.combinations(range(n), size)]


def _group_mask(groups, n: int, device) -> torch.Tensor:
    """The groups' members as a mask [G, N] (bool)."""
    mask = torch.zeros(len(groups), n, dtype=torch.bool, device=device)
    for j, g in enumerate(groups):
        mask[j, list(g)] = True
    return mask


def meeting_finals(starts, jammer, members, a, m, home, lo, hi) -> torch.Tensor:
    """Finals [R, P, N, D] where each row's members meet at timeslot k: starts [R, N, D], the
    first jammer's position [R, 2] (its bearing sets the line), members [R, N] (bool), a [R]
    = (T-1)/k, meeting points m [R, P, D], the other UAVs' finals ``home`` [R, 1 or P, N, D],
    the target cell's bounds lo / hi. The members meet on a short line across the jammer's
    bearing, ``RENDEZVOUS_GAP_M`` apart, in the order of their starts along it (ties by index,
    so the plan does not depend on the UAVs' numbering), not on one point: coincident UAVs'
    bearings would be the rounding's, and so their antenna gains; across the bearing each pair's
    gains are G(90 deg). A member's final f_i = a (m + o_i) - (a - 1) p_i is clipped into the
    cell (a clipped member passes near m, not at it)."""
    n, dims, dtype = starts.shape[1], starts.shape[-1], starts.dtype
    centre = (members.sum(1).to(dtype) - 1) / 2  # [R]
    ahead = torch.ones(n, n, dtype=torch.bool, device=starts.device).tril(-1)  # ties on the line: by index
    a = a.view(-1, 1, 1, 1)
    bearing = jammer.unsqueeze(1) - m[..., :2]  # [R, P, 2]
    across = torch.stack([-bearing[..., 1], bearing[..., 0]], -1)
    across = across / torch.linalg.vector_norm(across, dim=-1, keepdim=True).clamp_min(1e-12)
    if dims == 3:
        across = torch.cat([across, torch.zeros_like(across[..., :1])], -1)
    along = (starts.unsqueeze(1) * across.unsqueeze(2)).sum(-1)  # [R, P, N]
    mem = members.view(-1, 1, 1, n)
    # [R, P, N, N]: UAV j ahead of UAV i on the line
    before = (along.unsqueeze(-1) > along.unsqueeze(-2)) | ((along.unsqueeze(-1) == along.unsqueeze(-2)) & ahead)
    rank = (before & mem).sum(-1).to(dtype)  # a member's place among the members
    place = (rank - centre.view(-1, 1, 1)) * RENDEZVOUS_GAP_M
    at = m.unsqueeze(2) + place.unsqueeze(-1) * across.unsqueeze(2)  # [R, P, N, D]
    met = torch.minimum(torch.maximum(a * at - (a - 1) * starts.unsqueeze(1), lo), hi)
    return torch.where(members.view(-1, 1, n, 1), met, home.expand_as(met))


def _exact_box(starts, members, a, lo, hi) -> tuple[torch.Tensor, torch.Tensor]:
    """Where a group meeting at timeslot k leaves every member's final in the target cell
    unclipped: starts [..., N, D], members [..., N] (bool), a [...] = (T-1)/k -> the box's
    corners [..., D], the intersection over the members of (lo + (a - 1) p_i) / a ..
    (hi + (a - 1) p_i) / a (empty where a corner's low exceeds its high)."""
    a = a.unsqueeze(-1).unsqueeze(-1)
    own_lo, own_hi = (lo + (a - 1) * starts) / a, (hi + (a - 1) * starts) / a  # [..., N, D]
    inf = torch.tensor(float("inf"), dtype=own_lo.dtype, device=own_lo.device)
    mem = members.unsqueeze(-1)
    return torch.where(mem, own_lo, -inf).amax(-2), torch.where(mem, own_hi, inf).amin(-2)


def rendezvous(
    problem: EpochProblem,
    dtype,
    device,
    score,
    *,
    grid: int = RENDEZVOUS_GRID,
    keep: int = RENDEZVOUS_KEEP,
    rounds: int = RENDEZVOUS_ROUNDS,
) -> torch.Tensor:
    """The best rendezvous plan per scene, [S, 1, N, D]: the members of a group (each of
    :func:`rendezvous_groups`) fly straight to a meeting point m at timeslot k (1 <= k <= T-2)
    and on, so their finals are f_i = a (m + o_i) - (a - 1) p_i (a = (T-1)/k, p_i the starts,
    o_i a member's place on a line ``RENDEZVOUS_GAP_M`` apart across the first jammer's bearing,
    in the order of the starts along it), clipped into the target cell (a clipped member passes
    near m, not at it); the other UAVs keep their formation (the formation-keeping plan). Two
    members' finals are about (a - 1) |p_i - p_j| apart, whatever m, so rules 2-3 keep a group
    and a timeslot where its starts are spread enough; ``score`` repairs the rest, as the search
    does. m is searched over two boxes: the one the swarm flies over (its starts and the target
    cell), and the one where every member's final is in the cell unclipped (the intersection
    over the members of (low + (a - 1) p_i) / a .. (high + (a - 1) p_i) / a; the first box
    again where it is empty): ``grid`` points per axis in each, then ``rounds`` rounds of
    refinement on the ``keep`` best rows per scene (the module's defaults; more: a longer
    search, as ``scripts/best_known.py`` runs). The plan returned is within the speed limit's
    reach, not repaired (the search's genes are Baldwinian: it repairs what it scores). A scene
    keeps the formation-keeping plan where no rendezvous beats it."""
    if isinstance(grid, bool) or not isinstance(grid, int) or grid < 2:
        raise ValueError(f"rendezvous: grid must be an int >= 2 (points per axis), got {grid!r}")
    for name, v in (("keep", keep), ("rounds", rounds)):
        if isinstance(v, bool) or not isinstance(v, int) or v < (1 if name == "keep" else 0):
            raise ValueError(f"rendezvous: {name} must be an int >= {1 if name == 'keep' else 0}, got {v!r}")
    geo = problem.geometry
    s, n, dims, tt = problem.n_scenarios, problem.n_uavs, geo.dims, geo.timeslots
    starts = problem.starts.to(device, dtype)
    kept = keep_formation(starts, problem.target_cell, geo.corridor_shift_m, geo.altitude_m).unsqueeze(1)
    groups = rendezvous_groups(n)
    if tt < 3 or not groups:  # no timeslot on the way, or no pair
        return kept
    lo, hi = (torch.as_tensor(b, dtype=dtype, device=device) for b in geo.bounds(problem.target_cell))
    box_lo, box_hi = torch.minimum(starts.amin(1), lo), torch.maximum(starts.amax(1), hi)  # [S, D]
    # the rows: every (scene, timeslot, group), scene-major
    combos = [(k, g) for k in range(1, tt - 1) for g in groups]
    c = len(combos)
    a_c = torch.tensor([(tt - 1) / k for k, _ in combos], dtype=dtype, device=device)
    member_c = _group_mask(groups, n, device).repeat(tt - 2, 1)  # combos are timeslot-major
    scene_all = torch.arange(s, device=device).repeat_interleave(c)
    combo_all = torch.arange(c, device=device).repeat(s)

    jam0 = problem.jammers()[:, 0].to(device, dtype)[..., :2]  # [S, 2]

    def plans(scene, combo, m):  # rows' scenes and combos [R], meeting points [R, P, D] -> finals [R, P, N, D]
        return meeting_finals(starts[scene], jam0[scene], member_c[combo], a_c[combo], m, kept[scene], lo, hi)

    def best_of(scene, combo, m):  # -> each row's best key [R], point [R, D] and its index [R]
        keys = score(problem.subset(scene.to(problem.starts.device)), plans(scene, combo, m)).to(dtype)
        key, pick = keys.max(1)
        return key, m[torch.arange(m.shape[0], device=device), pick], pick

    axis = torch.linspace(0.0, 1.0, grid, dtype=dtype, device=device)
    frac = torch.cartesian_prod(*[axis] * dims).view(1, -1, dims)
    # two boxes per row: the one the swarm flies over, and the one where every member's final is
    # in the cell (exact meetings; the first box again where there is none)
    span = (box_hi - box_lo)[scene_all]
    ex_lo, ex_hi = _exact_box(starts[scene_all], member_c[combo_all], a_c[combo_all], lo, hi)  # [R, D]
    empty = (ex_lo > ex_hi).any(1, keepdim=True)
    ex_lo, ex_hi = torch.where(empty, box_lo[scene_all], ex_lo), torch.where(empty, box_hi[scene_all], ex_hi)
    ex_span = ex_hi - ex_lo
    first = box_lo[scene_all].unsqueeze(1) + frac * span.unsqueeze(1)
    exact = ex_lo.unsqueeze(1) + frac * ex_span.unsqueeze(1)
    key, point, pick = best_of(scene_all, combo_all, torch.cat([first, exact], 1))
    span = torch.where((pick < frac.shape[1]).unsqueeze(1), span, ex_span)
    # the RENDEZVOUS_KEEP best rows of each scene, refined
    keep = min(keep, c)
    top = key.view(s, c).topk(keep, dim=1).indices  # [S, keep]
    rows = (torch.arange(s, device=device).unsqueeze(1) * c + top).flatten()
    scene, combo, key, point = scene_all[rows], combo_all[rows], key[rows], point[rows]
    step = span[rows] / (grid - 1)
    lo_r, hi_r = box_lo[scene].unsqueeze(1), box_hi[scene].unsqueeze(1)
    unit = torch.tensor([-1.0, 0.0, 1.0], dtype=dtype, device=device)
    pattern = torch.cartesian_prod(*[unit] * dims).view(1, -1, dims)
    for _ in range(rounds):
        step = step / 2
        m = torch.minimum(torch.maximum(point.unsqueeze(1) + pattern * step.unsqueeze(1), lo_r), hi_r)
        k2, p2, _ = best_of(scene, combo, m)
        better = k2 > key
        key, point = torch.where(better, k2, key), torch.where(better.unsqueeze(1), p2, point)
    # per scene, its best row, where that beats the formation-keeping plan
    key, pick = key.view(s, keep).max(1)
    rows = torch.arange(s, device=device) * keep + pick
    # as the search sees it (a final out of the cell or reach moved into it), so that a search
    # started from it starts from the plan scored
    plan = problem.within_reach(plans(scene[rows], combo[rows], point[rows].unsqueeze(1)))  # [S, 1, N, D]
    base = score(problem, kept).to(dtype)[:, 0]
    return torch.where((key > base).view(s, 1, 1, 1), plan, kept)


def meet(problem: EpochProblem, finals: torch.Tensor, score) -> torch.Tensor:
    """A plan's closest passes made exact (rules 1-2; a learner's decoding): finals [S, N, D] ->
    finals [S, N, D] within the speed limit's reach, not repaired (``score`` as a seed takes it,
    the module's docstring: the planner's repair is in it, and
    :func:`uavswarm.planners.scenarios.candidate_finals` gives the plan it scored).

    A regressor trained on rule 2's plans, whose pairs pass within a metre of each other on the
    way, predicts a pass metres wide, and loses its links. For each group of
    :func:`rendezvous_groups`, this takes the timeslot k where the members' straight paths to
    ``finals`` are closest (1 <= k <= T-2; under rule 1 the epoch's end as well, a pile-up), and
    moves the members' finals so that they meet there, at their mean position at k
    (:func:`meeting_finals`; projected, where there is one, into the box where every member's
    final stays in the target cell unclipped); the other UAVs keep their finals. A meeting of
    three or more UAVs breaks rule 2 at the finals, and the repair's pushes then break the
    meeting; so in the plane the whole swarm's pass also becomes a chain
    (:func:`chain_finals` with ``all_pairs``): at the swarm's closest timeslot, about its mean
    there, the UAVs in the order the plan has them along a line across the first jammer's
    bearing (turned by each of ``MEET_LINE_TURNS_DEG``), each as near the one before it as
    every pair's finals allow (20 m x 1.002 under rule 2, 1 mm under rule 1). The plan returned
    is the best of ``finals`` and these candidates (one per group, one per turn) by ``score``
    (``finals`` on ties), so it is never below ``finals``. It searches nothing: each candidate is
    the plan's own pass, so a plan without near passes gains little (``python benchmarks/meet.py``
    runs it on every row of an evaluation, the formation-keeping plan included). Rule 3 forbids
    a meeting: there it refuses by name."""
    if problem.rule not in (1, 2):
        raise ValueError(f"meet: a meeting breaks rule {problem.rule}; expected rule 1 or 2")
    geo = problem.geometry
    s, n, tt = problem.n_scenarios, problem.n_uavs, geo.timeslots
    groups = rendezvous_groups(n)
    last = tt - 1 if problem.rule == 1 else tt - 2
    dtype, device = finals.dtype, finals.device
    finals = problem.within_reach(finals)
    if last < 1 or not groups:  # no timeslot to meet at, or no pair
        return finals
    starts = problem.starts.to(device, dtype)
    lo, hi = (torch.as_tensor(b, dtype=dtype, device=device) for b in geo.bounds(problem.target_cell))
    ks = torch.arange(1, last + 1, dtype=dtype, device=device)  # [K]
    path = starts.unsqueeze(1) + (ks / (tt - 1)).view(1, -1, 1, 1) * (finals - starts).unsqueeze(1)  # [S, K, N, D]
    member = _group_mask(groups, n, device)
    w = member.to(dtype) / member.sum(1, keepdim=True).to(dtype)  # [G, N]
    centre = torch.einsum("gn,sknd->sgkd", w, path)  # the members' mean position [S, G, K, D]
    dist = torch.linalg.vector_norm(path.unsqueeze(1) - centre.unsqueeze(3), dim=-1)  # [S, G, K, N]
    spread = torch.where(member.view(1, -1, 1, n), dist, torch.zeros_like(dist)).amax(-1)  # [S, G, K]
    pick = spread.argmin(-1)  # [S, G]: each group's closest timeslot
    mean = centre.gather(2, pick.view(s, -1, 1, 1).expand(-1, -1, 1, centre.shape[-1])).squeeze(2)  # [S, G, D]
    a = (tt - 1) / ks[pick]  # [S, G]
    ex_lo, ex_hi = _exact_box(starts.unsqueeze(1), member.unsqueeze(0), a, lo, hi)  # [S, G, D]
    box = (ex_lo <= ex_hi).all(-1, keepdim=True)
    m = torch.where(box, torch.minimum(torch.maximum(mean, ex_lo), ex_hi), mean)
    jam = problem.jammers()[:, 0].to(device, dtype)[..., :2]  # [S, 2]
    g = len(groups)
    scene = torch.arange(s, device=device).repeat_interleave(g)
    cand = meeting_finals(
        starts[scene],
        jam[scene],
        member.repeat(s, 1),
        a.reshape(-1),
        m.reshape(-1, 1, m.shape[-1]),
        finals[scene].unsqueeze(1),
        lo,
        hi,
    ).view(s, g, n, -1)
    cand = torch.cat([finals.unsqueeze(1), cand], 1)  # [S, 1 + G, N, D]
    if geo.dims == 2:  # the whole swarm's pass as a chain whose every pair keeps the rule at the finals
        c = mean[:, -1]  # the last group is the swarm: its mean at its closest timeslot [S, 2]
        at = path.gather(1, pick[:, -1].view(s, 1, 1, 1).expand(-1, 1, n, 2)).squeeze(1)  # [S, N, 2]
        bearing = jam - c
        across = torch.atan2(bearing[:, 1], bearing[:, 0]) + math.pi / 2
        turn = torch.tensor(MEET_LINE_TURNS_DEG, dtype=dtype, device=device) * (math.pi / 180)
        ang = across.unsqueeze(1) + turn  # [S, L]
        u = torch.stack([ang.cos(), ang.sin()], -1)  # [S, L, 2]
        order = ((at - c.unsqueeze(1)).unsqueeze(1) * u.unsqueeze(2)).sum(-1).argsort(-1)  # [S, L, N]
        sep = problem.radio.min_separation_m * (1.0 + CHAIN_MARGIN) if problem.rule > 1 else 0.0
        lines = chain_finals(starts, a[:, -1], u, order.unsqueeze(2), c.unsqueeze(1), sep, lo, hi, all_pairs=True)
        cand = torch.cat([cand, problem.within_reach(lines.view(s, -1, n, 2))], 1)  # [S, 1 + G + L, N, 2]
    best = score(problem, cand).argmax(1)  # the first of the best: finals on ties
    return cand[torch.arange(s, device=device), best]


#: the chain seed's search (:func:`chain`): CHAIN_ANGLES directions of the line over 180 degrees,
#: CHAIN_CENTRES points per axis of the box of its centres, every order of the UAVs along it (up
#: to CHAIN_ALL_ORDERS_UP_TO UAVs; beyond, the starts' order along the line and its reverse), the
#: CHAIN_KEEP best candidates kept per scene; under rules 1-2 a coarse pass first
#: (CHAIN_COARSE_ANGLES directions, the box's centre) over every timeslot picks each scene's k
CHAIN_ANGLES = 12
CHAIN_CENTRES = 3
CHAIN_COARSE_ANGLES = 4
CHAIN_KEEP = 4
CHAIN_ALL_ORDERS_UP_TO = 4
#: how far (relative) a chain's pairs of finals stay beyond the minimum separation, so that the
#: planners' repair (which pushes pairs closer than 1.001 times it) leaves the chain as it is
CHAIN_MARGIN = 2e-3


def _line_places(p, av, uu, sep: float) -> torch.Tensor:
    """Where the UAVs stand along a line at timeslot k, [S, L, O, N] (the first at 0): p
    [S, L, O, N, 2] the starts in line order, av [S, 1, 1] = (T-1)/k, uu [S | 1, L, 1, 2] the
    line's direction. Consecutive UAVs i, j are g u apart, so their finals are a g u - w apart, w
    = (a - 1) (p_j - p_i): each pair forbids the gaps in the open interval of |a g u - w| < sep,
    ((u.w - r) / a, (u.w + r) / a) with r = sqrt((u.w)^2 - |w|^2 + sep^2) where real (else none).
    Each UAV goes to the least place at least ``RENDEZVOUS_GAP_M`` beyond the one before it that
    no interval with any earlier UAV forbids, so the finals of every pair are at least sep apart.
    A round jumps to the farthest end of the intervals the place is in (every place between is
    in one of them too) and leaves those intervals behind for good, so j + 1 rounds settle the
    j-th UAV."""
    n = p.shape[-2]
    a, u = av.unsqueeze(-1), uu.unsqueeze(-2)  # [S, 1, 1, 1], [S | 1, L, 1, 1, 2]
    place = [torch.zeros_like(p[..., 0, 0])]
    for j in range(1, n):
        w = (a - 1).unsqueeze(-1) * (p[..., j : j + 1, :] - p[..., :j, :])  # [S, L, O, j, 2]
        uw, ww = (w * u).sum(-1), (w * w).sum(-1)
        disc = uw * uw - ww + sep * sep
        r = disc.clamp_min(0.0).sqrt()
        none = torch.full_like(uw, -1.0)  # no gap >= 0 is forbidden
        low = torch.where(disc > 0, (uw - r) / a, none)
        high = torch.where(disc > 0, (uw + r) / a, none)
        before = torch.stack(place, -1)  # [S, L, O, j]
        at = place[-1] + RENDEZVOUS_GAP_M
        for _ in range(j + 1):
            gap = at.unsqueeze(-1) - before
            inside = (gap > low) & (gap < high)
            at = torch.maximum(at, torch.where(inside, before + high, at.unsqueeze(-1)).amax(-1))
        place.append(at)
    return torch.stack(place, -1)


def chain_finals(starts, a, u, orders, centres, sep: float, lo, hi, *, all_pairs: bool = False) -> torch.Tensor:
    """Finals [S, L, O, M, N, 2] of chains: starts [S, N, 2], a [S] = (T-1)/k (k the timeslot
    where the swarm is on the line), line directions u [L, 2] (unit; [S, L, 2]: each scene's
    own), orders [S, L, O, N] (the UAVs along the line), centres [S, M, 2] (the chain's mean at
    k), ``sep`` the least distance between two UAVs' finals (0: none), the target cell's bounds
    lo / hi.

    Consecutive UAVs i, j are g u apart at k, so their finals are a g u - w apart, w = (a - 1)
    (p_j - p_i). g is the least gap with finals ``sep`` apart: where |w| >= sep any gap is (g =
    ``RENDEZVOUS_GAP_M``, 1 mm), else the larger root of |a g u - w| = sep, g = (u.w +
    sqrt((u.w)^2 - |w|^2 + sep^2)) / a (the smaller root is negative). A UAV's final is
    f_i = p_i + a (x_i - p_i), clipped into the cell. Pairs that are not neighbours on the line
    are left to the repair; with ``all_pairs`` each UAV instead stands where no earlier UAV's
    pair breaks ``sep`` either (:func:`_line_places`), so every pair of finals is ``sep`` apart
    (before the cell's clip)."""
    s, n = starts.shape[:2]
    p = starts.view(s, 1, 1, n, 2).expand(s, *orders.shape[1:3], n, 2)
    p = p.gather(3, orders.unsqueeze(-1).expand(*orders.shape, 2))  # [S, L, O, N, 2] in line order
    av = a.view(s, 1, 1)
    uu = (u if u.dim() == 3 else u.unsqueeze(0)).unsqueeze(2)  # [S | 1, L, 1, 2]
    if all_pairs:
        along = _line_places(p, av, uu, sep)
    else:
        w = (av - 1).unsqueeze(-1).unsqueeze(-1) * (p[..., 1:, :] - p[..., :-1, :])  # [S, L, O, N-1, 2]
        uw, ww = (w * uu.unsqueeze(-2)).sum(-1), (w * w).sum(-1)
        root = (uw + (uw * uw - ww + sep * sep).clamp_min(0.0).sqrt()) / av.unsqueeze(-1)
        g = torch.where(ww >= sep * sep, torch.zeros_like(uw), root).clamp_min(RENDEZVOUS_GAP_M)
        along = torch.cat([torch.zeros_like(g[..., :1]), g.cumsum(-1)], -1)
    x = (along - along.mean(-1, keepdim=True)).unsqueeze(-1) * uu.unsqueeze(-2)  # [S, L, O, N, 2] about the centre
    at = x.unsqueeze(3) + centres.view(s, 1, 1, -1, 1, 2)  # [S, L, O, M, N, 2]
    pm = p.unsqueeze(3)
    f = pm + a.view(s, 1, 1, 1, 1, 1) * (at - pm)
    mine = torch.empty_like(f).scatter_(4, orders.view(*orders.shape[:3], 1, n, 1).expand_as(f), f)  # by UAV
    return torch.minimum(torch.maximum(mine, lo), hi)


def chain(
    problem: EpochProblem,
    dtype,
    device,
    score,
    *,
    angles: int = CHAIN_ANGLES,
    centres: int = CHAIN_CENTRES,
    keep: int = CHAIN_KEEP,
) -> torch.Tensor:
    """The ``keep`` best chains per scene, [S, keep, N, 2] (within the speed limit's reach, not
    repaired): every UAV flies straight to its final, and at a timeslot k they are on one line,
    each as close to its neighbour on it as the rule lets their finals be
    (:func:`chain_finals`). Under rule 3 k is the epoch's end: the finals are a line of UAVs
    20 m apart (x 1.002). Under rule 2 the line is where the swarm passes at k, each pair of
    neighbours' finals 20 m apart where their starts are too close for more; under rule 1 a
    pile-up on a line, 1 mm apart. Under rules 1-2 a coarse pass over every k (1 .. T-1)
    picks each scene's. Searched: ``angles`` directions of the line, every order of the UAVs
    along it (beyond ``CHAIN_ALL_ORDERS_UP_TO`` UAVs, the starts' order along it and its reverse),
    and ``centres`` x ``centres`` centres over the box where every final stays in the cell
    unclipped (the flown-over box where there is none), each candidate scored by ``score`` (the
    search's repair). The best plans measured under rules 2-3 have this shape, neighbours on a line
    across the jammer's bearing at the limit of the rule (docs/planners.md); the directions span
    180 degrees, so no jammer is assumed."""
    for name, v, least in (("angles", angles, 1), ("centres", centres, 1), ("keep", keep, 1)):
        if isinstance(v, bool) or not isinstance(v, int) or v < least:
            raise ValueError(f"chain: {name} must be an int >= {least}, got {v!r}")
    geo = problem.geometry
    if geo.dims != 2:
        raise ValueError("the chain seed lays the swarm on a line in the plane: 3-D plans have no chain")
    s, n, tt = problem.n_scenarios, problem.n_uavs, geo.timeslots
    starts = problem.starts.to(device, dtype)
    lo, hi = (torch.as_tensor(b, dtype=dtype, device=device) for b in geo.bounds(problem.target_cell))
    sep = problem.radio.min_separation_m * (1.0 + CHAIN_MARGIN) if problem.rule > 1 else 0.0
    box_lo, box_hi = torch.minimum(starts.amin(1), lo), torch.maximum(starts.amax(1), hi)
    every = torch.ones(s, n, dtype=torch.bool, device=device)

    def lines(count):  # count directions over 180 degrees -> [L, 2]
        ang = torch.arange(count, dtype=dtype, device=device) * (math.pi / count)
        return torch.stack([ang.cos(), ang.sin()], -1)

    def orders_of(u):  # -> [S, L, O, N]
        if n <= CHAIN_ALL_ORDERS_UP_TO:
            perms = torch.tensor(list(itertools.permutations(range(n))), device=device)
            return perms.view(1, 1, -1, n).expand(s, u.shape[0], -1, n)
        along = (starts.unsqueeze(1) * u.view(1, -1, 1, 2)).sum(-1).argsort(-1)  # [S, L, N]
        return torch.stack([along, along.flip(-1)], 2)

    def candidates(a, count, m):  # -> finals [S, C, N, 2], keys [S, C]
        ex_lo, ex_hi = _exact_box(starts, every, a, lo, hi)
        empty = (ex_lo > ex_hi).any(1, keepdim=True)
        ex_lo, ex_hi = torch.where(empty, box_lo, ex_lo), torch.where(empty, box_hi, ex_hi)
        axis = (
            torch.linspace(0.0, 1.0, m, dtype=dtype, device=device)
            if m > 1
            else torch.full((1,), 0.5, dtype=dtype, device=device)
        )
        frac = torch.cartesian_prod(axis, axis).view(1, -1, 2)
        u = lines(count)
        f = chain_finals(
            starts, a, u, orders_of(u), ex_lo.unsqueeze(1) + frac * (ex_hi - ex_lo).unsqueeze(1), sep, lo, hi
        )
        f = f.reshape(s, -1, n, 2)
        return f, score(problem, f).to(dtype)

    if problem.rule == 3 or tt < 3:
        a = torch.ones(s, dtype=dtype, device=device)  # the finals on the line
    else:  # each scene's timeslot, by a coarse pass over every one
        ks = torch.arange(1, tt, dtype=dtype, device=device)
        best = []  # per k, each scene's best coarse key [S]
        for k in ks.tolist():
            _, keys = candidates(torch.full((s,), (tt - 1) / k, dtype=dtype, device=device), CHAIN_COARSE_ANGLES, 1)
            best.append(keys.amax(1))
        a = (tt - 1) / ks[torch.stack(best, 1).argmax(1)]
    f, keys = candidates(a, angles, centres)
    top = keys.topk(min(keep, keys.shape[1]), dim=1).indices  # [S, keep], best first
    return problem.within_reach(f[torch.arange(s, device=device).unsqueeze(1), top])


#: seed name -> its plans
SEEDS: dict[str, Callable] = {"grid": _grid, "pileup": _pileup, "rendezvous": rendezvous, "chain": chain}


def check_seeds(names) -> tuple[str, ...]:
    """The seed names as a tuple, each a key of :data:`SEEDS`, none twice; else ``ValueError``."""
    if isinstance(names, str) or not isinstance(names, (list, tuple)):
        raise ValueError(f"seeds must be a list of names from {list(SEEDS)}, got {names!r}")
    bad = [x for x in names if x not in SEEDS]
    if bad:
        raise ValueError(f"unknown seed(s) {bad}; expected some of {list(SEEDS)}")
    if len(set(names)) != len(names):
        raise ValueError(f"seeds names one twice: {list(names)}")
    return tuple(names)


def seed_plans(problem: EpochProblem, names, dtype, device, score) -> torch.Tensor:
    """Every named seed's candidate finals, [S, M, N, D] (M: all of their candidates);
    ``score`` as a seed takes it (the module's docstring)."""
    return torch.cat([SEEDS[name](problem, dtype, device, score) for name in check_seeds(names)], dim=1)
