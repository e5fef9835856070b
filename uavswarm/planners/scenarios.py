"""uavswarm.planners.scenarios: the GA for every scenario of the paper, and the baselines.

Every solver of a one-epoch problem has the same interface, ``solver(problem, *, generator,
...) -> EpochSolution``, so that evaluation treats the GA, the baselines and (later) the
learners alike: ``SOLVERS["ga" | "null_to_jammer" | "random"]`` or :func:`solve_epoch`.

Scenarios (MODEL.md section 4):

- :func:`static_antenna`: nulls only, UAVs fixed (``uavswarm.problems.inputs.FORMATIONS``);
- :func:`static_formation`: positions and nulls in a fixed cell, or positions only with the
  nulls at the jammer;
- :func:`progressing`: one epoch, start -> target cell, finals as genes with the linear blend
  (as released), or every timeslot's positions as genes under the speed limit;
- :func:`mission`: epochs chained until the swarm's centroid reaches the goal;
- :func:`adaptive`: a mission toward a target in any direction, solved in the rotated frame.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import torch

from uavswarm.physics.geometry import (
    AdaptiveFrame,
    Cell,
    GeometryConfig,
    check_collisions,
    check_rule,
    interpolate,
    keep_formation,
    limit_steps,
)
from uavswarm.physics.radio import RadioConfig, link_metrics, nulls_toward
from uavswarm.planners.cmaes import CMAESConfig
from uavswarm.planners.exhaustive import ExhaustiveConfig, exhaustive_discrete  # noqa: F401 - part of the solvers API
from uavswarm.planners.ga import GAConfig, GAResult, GeneSpace
from uavswarm.planners.optimize import optimize, optimizer_name
from uavswarm.planners.seeds import seed_plans
from uavswarm.planners.solution import EpochSolution, make_solution
from uavswarm.problems.epoch import (
    EpochProblem,
    Score,
    computed_nulls,
    repair_plan,
    score_finals,
    score_trajectories,
    start_metrics,
)

__all__ = [
    "EpochSolution",
    "StaticSolution",
    "MissionSolution",
    "progressing",
    "candidate_finals",
    "candidate_score",
    "null_to_jammer",
    "random_finals",
    "SOLVERS",
    "solve_epoch",
    "static_antenna",
    "static_formation",
    "mission",
    "adaptive",
    "exhaustive_discrete",
]

STATIC_ANTENNA_GA = GAConfig(population=100, generations=100)


def _finals_space(problem: EpochProblem, discrete: bool, dtype, device) -> GeneSpace:
    n = problem.n_uavs
    lo, hi = problem.geometry.bounds(problem.target_cell)  # the target cell (and the altitude band in 3-D)
    low = torch.tensor(lo, dtype=dtype, device=device).repeat(n)
    high = torch.tensor(hi, dtype=dtype, device=device).repeat(n)
    step = None
    if discrete:
        if problem.geometry.dims == 3:
            raise ValueError(
                "discrete=True puts the finals on the target cell's grid, a plane: 3-D plans are continuous"
            )
        k = problem.geometry.grid_n - 1
        step = ((high - low) / k).clamp_min(1e-9)
    return GeneSpace(low, high, step)


def progressing(
    problem: EpochProblem,
    cfg: GAConfig = GAConfig(),
    *,
    generator: torch.Generator,
    discrete: bool = False,
    per_timeslot: bool = False,
    seed_formation: bool = True,
    seed_finals: torch.Tensor | None = None,
    dtype=torch.float32,
    progress=None,
    _scored_seeds: tuple | None = None,
) -> EpochSolution:
    """GA for one epoch of the progressing swarm (nulls at the jammer).

    ``discrete``: finals on the target grid ({60, 80, 100, 120} x {0, 20, 40, 60} for the
    released cells), as the discrete training set. ``per_timeslot``: every timeslot's positions
    are genes (t = 1..T-1, in the corridor box, the last one in the target cell), each step
    clipped to the speed limit before scoring (the returned plan is the clipped one); a plan
    whose clipped final ends outside the target cell is infeasible, its violation the distance
    (``CELL_ATOL_M``).

    ``seed_formation``: one individual of the initial population is the formation-keeping plan
    (the formation translated by one corridor cell, i.e. the ``null_to_jammer`` baseline). It
    keeps every pair distance of the starts, so under rules 2 and 3 a feasible plan is in the
    population from the start whenever the starts themselves are 20 m apart, and the GA can
    never return less than that baseline.

    ``seed_finals`` [S, N, D]: start the search from these finals instead of the formation plan
    (e.g. to polish a policy's plans; README, "PPO at and above the planners", measured it as a
    relabelling teacher); the result is never worse than that plan.

    A :class:`~uavswarm.planners.optimize.HybridConfig` with ``runs`` > 1 plans through
    :func:`_runs`: each run a copy of the scenes in one batch, each scene's best run kept.
    (``_scored_seeds``: the seeds' candidates and rank keys, as :func:`_runs` makes them once for
    all its copies.)
    """
    s, n, dims = problem.n_scenarios, problem.n_uavs, problem.geometry.dims
    if seed_finals is not None and tuple(seed_finals.shape) != (s, n, dims):
        raise ValueError(
            f"seed_finals must have shape {(s, n, dims)} (the problems' finals), got {tuple(seed_finals.shape)}"
        )
    if getattr(cfg, "runs", 1) > 1:
        return _runs(
            problem,
            cfg,
            generator=generator,
            discrete=discrete,
            per_timeslot=per_timeslot,
            seed_formation=seed_formation,
            seed_finals=seed_finals,
            dtype=dtype,
            progress=progress,
        )
    t0 = time.perf_counter()
    device = generator.device
    tt = problem.geometry.timeslots
    starts = problem.starts.to(device, dtype)
    kept = keep_formation(
        starts, problem.target_cell, problem.geometry.corridor_shift_m, problem.geometry.altitude_m
    )  # [S, N, D]

    if seed_finals is not None:
        kept = problem.target_cell.clip(seed_finals.to(device, dtype)) if dims == 2 else seed_finals.to(device, dtype)
        seed_formation = True

    def seeded(plan):  # the formation-keeping plan (or seed_finals) as the search's starting point
        return plan if seed_formation else None

    repair = _repair_rounds(problem, cfg, discrete or per_timeslot)
    if problem.optimise_nulls and (discrete or per_timeslot):
        raise ValueError(
            "optimise_nulls: the null stage turns the nulls of continuous finals; not with "
            + ("discrete=True" if discrete else "per_timeslot=True")
        )
    seeds = getattr(cfg, "seeds", ())
    if seeds and (discrete or per_timeslot):
        raise ValueError(
            f"seeds {list(seeds)}: the seeds are one-epoch continuous finals; not with "
            + ("discrete=True" if discrete else "per_timeslot=True")
        )
    if not per_timeslot:
        space = _finals_space(problem, discrete, dtype, device)

        plan = _finals_plan(problem, discrete, repair)
        first = start_metrics(problem, dtype, device)  # timeslot 0, shared by every candidate: once
        res = optimize(
            lambda g: score_finals(problem, plan(g), first=first),
            space,
            cfg,
            s,
            generator=generator,
            dtype=dtype,
            device=device,
            progress=progress,
            seed=seeded(kept.reshape(s, -1)),
        )
        genes = res.best_genes
        if seeds:
            genes = _from_seeds(problem, cfg, space, res, repair, generator, dtype, _scored_seeds)
        finals = plan(genes.unsqueeze(1)).squeeze(1)
        polish = getattr(cfg, "polish", None)
        if polish is not None and not discrete:  # the memetic step: gradient ascent from the best plan
            from uavswarm.planners.gradient import gradient_plan

            finals = gradient_plan(problem, polish, generator=generator, seed=finals, dtype=dtype).finals
        traj = interpolate(starts, finals, tt)
        nulls = None
        if problem.optimise_nulls:  # the null stage: the offsets for these finals
            nulls = computed_nulls(problem, traj) + _null_stage(problem, finals, generator, dtype).unsqueeze(1)
        return make_solution(problem, traj, optimizer_name(cfg), t0, nulls=nulls, ga=res)
    if discrete:
        raise ValueError("per_timeslot=True takes continuous genes; discrete=True is for finals only")
    if dims == 3:
        raise ValueError(
            "per_timeslot=True plans in the plane; 3-D plans take the finals as genes (per_timeslot=False)"
        )
    start_cell, target = problem.geometry.start_cell, problem.target_cell
    box = Cell(
        min(start_cell.x_min, target.x_min),
        max(start_cell.x_max, target.x_max),
        min(start_cell.y_min, target.y_min),
        max(start_cell.y_max, target.y_max),
    )
    lows = [box.low] * (tt - 2) + [target.low]
    highs = [box.high] * (tt - 2) + [target.high]
    low = torch.tensor([c for xy in lows for _ in range(n) for c in xy], dtype=dtype, device=device)
    high = torch.tensor([c for xy in highs for _ in range(n) for c in xy], dtype=dtype, device=device)
    max_step = problem.geometry.max_step_m

    def plan(genes):  # [S, P, (T-1) N 2] -> clipped trajectories [S, P, T, N, 2]
        way = genes.view(s, genes.shape[1], tt - 1, n, 2)
        full = torch.cat([starts.view(s, 1, 1, n, 2).expand(-1, genes.shape[1], -1, -1, -1), way], dim=2)
        return limit_steps(full, max_step)

    space = GeneSpace(low, high)
    t_lo, t_hi = target.bounds(dtype, device)

    def score(genes):  # a final that the speed clip left outside the target cell breaks the plan
        traj = plan(genes)
        sc = score_trajectories(problem, traj)
        last = traj[..., -1, :, :]
        miss = ((t_lo - last).clamp_min(0) + (last - t_hi).clamp_min(0)).sum((-1, -2))
        out = miss > CELL_ATOL_M
        return Score(sc.fitness, sc.c_avg, sc.c_min, sc.feasible & ~out, sc.violation + torch.where(out, miss, 0.0))

    res = optimize(
        score,
        space,
        cfg,
        s,
        generator=generator,
        dtype=dtype,
        device=device,
        progress=progress,
        seed=seeded(interpolate(starts, kept, tt)[:, 1:].reshape(s, -1)),
    )
    traj = plan(res.best_genes.unsqueeze(1)).squeeze(1)
    return make_solution(problem, traj, optimizer_name(cfg), t0, ga=res)


#: how far (m, summed over the UAVs) a per-timeslot plan's finals may end outside the target cell
CELL_ATOL_M = 1e-4


def _repair_rounds(problem: EpochProblem, cfg, scored_as_is: bool) -> int:
    """The planner's repair rounds (``HybridConfig.repair``) of continuous finals under rules 2-3;
    rule 1 has nothing to repair, and grid finals or per-timeslot genes (``scored_as_is``) are
    scored as they are (as documented)."""
    return getattr(cfg, "repair", 0) if problem.rule > 1 and not scored_as_is else 0


def _runs(problem: EpochProblem, cfg, *, generator, seed_finals=None, **kw) -> EpochSolution:
    """:func:`progressing` under a hybrid's ``runs`` (``kw``: the rest of its arguments, every
    one): ``runs`` copies of the scenes planned as one batch by the same configuration with one
    run, and each scene's best copy by the feasibility-first rank. The seeds (``cfg.seeds``) are
    the same plans in every run: they are made and scored once, for the scenes, and each copy
    takes its scene's (a seed draws no random numbers, and a plan is scored alike in any batch, so
    this is the plan of seeding every copy anew, bit for bit). The solution is scored on
    ``problem`` itself; it keeps no optimiser history (``ga``: None)."""
    import dataclasses

    t0 = time.perf_counter()
    s, runs = problem.n_scenarios, cfg.runs
    copies = problem.subset(torch.arange(s, device=problem.starts.device).repeat(runs))  # copy r of scene i: r s + i
    if seed_finals is not None:  # (its shape checked by progressing)
        seed_finals = seed_finals.repeat(runs, 1, 1)
    scored = None
    if getattr(cfg, "seeds", ()) and not (kw["discrete"] or kw["per_timeslot"]):  # (else progressing refuses)
        cand, keys = _seed_candidates(
            problem, cfg.seeds, _repair_rounds(problem, cfg, False), kw["dtype"], generator.device
        )
        scored = (cand.repeat(runs, 1, 1, 1), keys.repeat(runs, 1))
    sol = progressing(
        copies,
        dataclasses.replace(cfg, runs=1),
        generator=generator,
        seed_finals=seed_finals,
        _scored_seeds=scored,
        **kw,
    )
    pick = sol.score.rank_key().view(runs, s).argmax(0)  # [S]: each scene's best run (the first on a tie)
    rows = pick * s + torch.arange(s, device=pick.device)
    nulls = sol.nulls[rows] if problem.optimise_nulls else None
    return make_solution(problem, sol.trajectory[rows], sol.algorithm, t0, nulls=nulls)


def _finals_plan(problem: EpochProblem, discrete: bool, repair: int):
    """genes [S, P, G] -> the finals scored [S, P, N, D]: the genes within the speed limit's reach
    (grid finals as they are: the scorer counts an unreachable one), or their repair."""
    s, n, dims = problem.n_scenarios, problem.n_uavs, problem.geometry.dims

    def plan(genes):
        f = genes.view(s, -1, n, dims)
        if not discrete:
            f = problem.within_reach(f)
        return repair_plan(problem, f, iterations=repair, blend_steps=0) if repair else f

    return plan


def candidate_finals(problem: EpochProblem, finals: torch.Tensor, repair: int) -> torch.Tensor:
    """Continuous finals [S, N, D] as the planner makes a plan of its genes: within the speed
    limit's reach, then ``repair`` push-apart rounds under rules 2-3 (0: none)."""
    s = problem.n_scenarios
    return _finals_plan(problem, False, repair if problem.rule > 1 else 0)(finals.reshape(s, 1, -1)).squeeze(1)


def candidate_score(repair: int):
    """``score(problems, finals [R, P, N, D]) -> rank keys [R, P]``: continuous finals scored as
    the planner scores its candidates (within the speed limit's reach, then ``repair`` push-apart
    rounds under rules 2-3; 0: none), as a seed that searches takes it
    (:mod:`uavswarm.planners.seeds`)."""

    def score(sub: EpochProblem, cand: torch.Tensor) -> torch.Tensor:
        plan = _finals_plan(sub, False, repair if sub.rule > 1 else 0)
        return score_finals(sub, plan(cand.reshape(*cand.shape[:2], -1))).rank_key()

    return score


def _seed_candidates(problem: EpochProblem, names, repair: int, dtype, device) -> tuple[torch.Tensor, torch.Tensor]:
    """The seeds' candidate finals [S, M, N, D] and their rank keys [S, M], scored as the search
    scores its candidates (``repair`` rounds)."""
    score = candidate_score(repair)
    cand = seed_plans(problem, names, dtype, device, score)
    return cand, score(problem, cand)


def _from_seeds(
    problem: EpochProblem, cfg, space: GeneSpace, res: GAResult, repair: int, generator, dtype, scored=None
):
    """The search's best genes [S, G], or, on the scenes where the best of the seed plans
    (``cfg.seeds``, scored as the search scores its candidates; ``scored``: those candidates and
    their keys, already made) ranks above them, that seed polished by ``cfg.seed_polish`` CMA-ES
    evaluations from it (which keep it if nothing beats it); with ``cfg.seed_starts`` > 1, the
    best of that many polished seeds, each CMA-ES from one of the scene's best candidates."""
    device = res.best_genes.device
    if scored is None:
        scored = _seed_candidates(problem, cfg.seeds, repair, dtype, device)
    cand, keys = scored  # [S, M, N, D], [S, M]
    seed_key, pick = keys.max(1)
    won = torch.nonzero(seed_key > res.score.rank_key().to(seed_key.dtype)).squeeze(1)
    if won.numel() == 0:
        return res.best_genes
    w = won.numel()
    k = min(cfg.seed_starts, keys.shape[1]) if cfg.seed_polish else 1
    if k > 1:  # a multi-start: the scene's k best candidates, copy j of scene won[i] at row j w + i
        top = keys[won].topk(k, dim=1).indices  # [W, k], best first
        start = cand[won.unsqueeze(1), top].transpose(0, 1).reshape(k * w, -1)
    else:
        start = cand[won, pick[won]].reshape(w, -1)
    if cfg.seed_polish:
        rows = won.repeat(k)
        sub = problem.subset(rows.to(problem.starts.device))
        sub_plan = _finals_plan(sub, False, repair)
        first = start_metrics(sub, dtype, device)
        polished = optimize(
            lambda g: score_finals(sub, sub_plan(g), first=first),
            space,
            CMAESConfig(budget=cfg.seed_polish, sigma0=cfg.seed_sigma, restarts="none"),
            sub.n_scenarios,
            generator=generator,
            dtype=dtype,
            device=device,
            seed=start,
        )
        start = polished.best_genes
        if k > 1:  # each scene's best start, by the feasibility-first rank (the first on a tie)
            best = polished.score.rank_key().view(k, w).argmax(0)
            start = start.view(k, w, -1)[best, torch.arange(w, device=best.device)]
    out = res.best_genes.clone()
    out[won] = start.to(out.dtype)
    return out


#: the null stage of a problem with ``optimise_nulls``: CMA-ES over the N offsets (degrees, in
#: [-180, 180], from 0: every null at the strongest jammer), the finals fixed
NULL_STAGE = CMAESConfig(budget=1000, sigma0=0.1)


def _null_stage(problem: EpochProblem, finals: torch.Tensor, generator: torch.Generator, dtype) -> torch.Tensor:
    """The null offsets [S, N] (degrees) that maximise the fitness of the finals [S, N, 2] with
    every UAV's null turned by its offset from its strongest jammer, held over the epoch: CMA-ES
    from 0 (``NULL_STAGE``; never worse than the strongest-jammer nulls). Searching the offsets
    beside the finals at once does worse at the same budget (24 genes for 8 UAVs, most of the
    landscape a null off the jammer); after the finals it gains up to 4x against two jammers."""
    s, n = problem.n_scenarios, problem.n_uavs
    f = finals.to(dtype).unsqueeze(1)
    wide = torch.full((n,), 180.0, dtype=dtype, device=f.device)
    res = optimize(
        lambda g: score_finals(problem, f.expand(-1, g.shape[1], -1, -1), null_offsets=g),
        GeneSpace(-wide, wide),
        NULL_STAGE,
        s,
        generator=generator,
        dtype=dtype,
        device=f.device,
        seed=torch.zeros(s, n, dtype=dtype, device=f.device),
    )
    return res.best_genes


def null_to_jammer(problem: EpochProblem, *, generator=None, dtype=torch.float32, **_) -> EpochSolution:
    """Baseline: no planning. The formation advances unchanged by one corridor cell and every
    null points at the jammer (finals clipped into the target cell)."""
    t0 = time.perf_counter()
    starts = problem.starts.to(dtype)
    finals = keep_formation(starts, problem.target_cell, problem.geometry.corridor_shift_m, problem.geometry.altitude_m)
    return make_solution(problem, interpolate(starts, finals, problem.geometry.timeslots), "null_to_jammer", t0)


def random_finals(
    problem: EpochProblem, *, generator: torch.Generator, nulls: str = "jammer", dtype=torch.float32, **_
) -> EpochSolution:
    """Baseline: finals uniform in the target cell; nulls at the jammer or uniform random
    (``nulls="random"``, one direction per UAV held over the epoch)."""
    t0 = time.perf_counter()
    s, n = problem.n_scenarios, problem.n_uavs
    finals = problem.target_cell.sample(s, n, generator=generator, dtype=dtype)
    if problem.geometry.dims == 3:  # and an altitude uniform in the band
        lo, hi = problem.geometry.altitude_m
        finals = torch.cat([finals, lo + (hi - lo) * torch.rand(s, n, 1, generator=generator, dtype=dtype)], -1)
    traj = interpolate(problem.starts.to(dtype), finals, problem.geometry.timeslots)
    if nulls == "jammer":
        return make_solution(problem, traj, "random", t0)
    if nulls != "random":
        raise ValueError(f"nulls must be 'jammer' or 'random', got {nulls!r}")
    angles = (torch.rand(s, 1, n, generator=generator, dtype=dtype) * 360.0 - 180.0).expand(-1, traj.shape[1], -1)
    return make_solution(problem, traj, "random", t0, nulls=angles)


def _ga_solver(problem, *, generator, cfg=GAConfig(), **kw):
    return progressing(problem, cfg, generator=generator, **kw)


def _cmaes_solver(problem, *, generator, cfg=None, **kw):
    return progressing(problem, cfg or CMAESConfig(), generator=generator, **kw)


SOLVERS = {"ga": _ga_solver, "cmaes": _cmaes_solver, "null_to_jammer": null_to_jammer, "random": random_finals}
#: the solvers that take a population optimiser's ``cfg``
PLANNERS = ("ga", "cmaes")


def solve_epoch(algorithm: str, problem: EpochProblem, *, generator: torch.Generator, **kw) -> EpochSolution:
    """Solve S one-epoch problems with a named solver (``ga``, ``null_to_jammer``, ``random``)."""
    try:
        solver = SOLVERS[algorithm]
    except KeyError:
        raise ValueError(f"unknown algorithm {algorithm!r}; expected one of {sorted(SOLVERS)}") from None
    return solver(problem, generator=generator, **kw)


# ----------------------------------------------------------------------------------------------
# static scenarios


@dataclass
class StaticSolution:
    """Static plans for S problems: positions [S, N, 2], nulls [S, N] and their link metrics
    ([S]: fitness, c_avg, c_min), feasibility under the rule, and the GA result."""

    positions: torch.Tensor
    nulls: torch.Tensor
    fitness: torch.Tensor
    c_avg: torch.Tensor
    c_min: torch.Tensor
    feasible: torch.Tensor
    ga: GAResult | None = None


def _static_score(pos, nulls, jam, radio, links, rule):
    m = link_metrics(pos, nulls, jam, radio, links, validate=False, keep_links=False)
    rep = check_collisions(pos.unsqueeze(-3), rule, radio.min_separation_m)
    shape = m.fitness.shape
    return Score(m.fitness, m.c_avg, m.c_min, (~rep.violated).expand(shape), rep.shortfall().expand(shape))


def static_antenna(
    positions,
    jammer,
    radio: RadioConfig | None = None,
    cfg: GAConfig = STATIC_ANTENNA_GA,
    *,
    generator: torch.Generator,
    links: str = "routed",
    dtype=torch.float32,
    progress=None,
) -> StaticSolution:
    """GA over the null directions only (genes in [-180, 180] degrees), UAVs fixed: positions
    [S, N, 2], jammer [S, 2]. Released defaults: population 100, 100 generations. One initial
    individual is the baseline (every null at the jammer), so the GA never returns less."""
    radio = radio or RadioConfig.preset("standard")
    pos = torch.as_tensor(positions, dtype=dtype)
    jam = torch.as_tensor(jammer, dtype=dtype).expand(pos.shape[0], 2)
    s, n = pos.shape[:2]
    space = GeneSpace(torch.full((n,), -180.0, dtype=dtype), torch.full((n,), 180.0, dtype=dtype))

    def evaluate(g):
        return _static_score(pos.unsqueeze(1), g, jam.unsqueeze(1), radio, links, 1)

    res = optimize(
        evaluate, space, cfg, s, generator=generator, dtype=dtype, progress=progress, seed=nulls_toward(pos, jam)
    )
    return StaticSolution(
        pos, res.best_genes, res.score.fitness, res.score.c_avg, res.score.c_min, res.score.feasible, res
    )


def static_formation(
    jammer,
    cell: Cell | None = None,
    radio: RadioConfig | None = None,
    cfg: GAConfig = GAConfig(),
    *,
    generator: torch.Generator,
    n_uavs: int = 4,
    rule: int = 1,
    optimise_nulls: bool = True,
    links: str = "routed",
    dtype=torch.float32,
    progress=None,
) -> StaticSolution:
    """GA over the positions in a fixed cell (default: the start cell) and, with
    ``optimise_nulls=True``, the null directions too; otherwise the nulls point at the jammer.
    Rules 2 and 3 both require the (static) positions pairwise >= the minimum separation."""
    rule = check_rule(rule)
    radio = radio or RadioConfig.preset("standard")
    cell = cell or GeometryConfig().start_cell
    jam = torch.as_tensor(jammer, dtype=dtype)
    jam = jam.view(-1, 2)
    s, n = jam.shape[0], n_uavs
    low = [*cell.low] * n + ([-180.0] * n if optimise_nulls else [])
    high = [*cell.high] * n + ([180.0] * n if optimise_nulls else [])
    space = GeneSpace(torch.tensor(low, dtype=dtype), torch.tensor(high, dtype=dtype))

    def split(g):
        pos = g[..., : 2 * n].reshape(*g.shape[:-1], n, 2)
        nulls = g[..., 2 * n :] if optimise_nulls else nulls_toward(pos, jam.view(s, *([1] * (g.dim() - 2)), 2))
        return pos, nulls

    def evaluate(g):
        pos, nulls = split(g)
        return _static_score(pos, nulls, jam.unsqueeze(1), radio, links, rule)

    res = optimize(evaluate, space, cfg, s, generator=generator, dtype=dtype, progress=progress)
    pos, nulls = split(res.best_genes)
    return StaticSolution(pos, nulls, res.score.fitness, res.score.c_avg, res.score.c_min, res.score.feasible, res)


# ----------------------------------------------------------------------------------------------
# multi-epoch missions


@dataclass
class MissionSolution:
    """Missions of S swarms. trajectory [S, E, T, N, 2] (the best solution matrix; epochs past a
    swarm's arrival are NaN), nulls [S, E, T, N], fitness / c_avg / c_min / feasible [S, E]
    (NaN / False past arrival), epochs [S] (epochs flown), reached [S] (goal reached within
    max_epochs), angle_deg [S] (adaptive: the rotation of the corridor frame; 0 otherwise)."""

    trajectory: torch.Tensor
    nulls: torch.Tensor
    fitness: torch.Tensor
    c_avg: torch.Tensor
    c_min: torch.Tensor
    feasible: torch.Tensor
    epochs: torch.Tensor
    reached: torch.Tensor
    angle_deg: torch.Tensor
    history: list = field(default_factory=list)


def mission(
    starts,
    jammer,
    goal_x,
    rule: int = 1,
    radio: RadioConfig | None = None,
    geometry: GeometryConfig | None = None,
    cfg: GAConfig = GAConfig(),
    *,
    generator: torch.Generator,
    algorithm: str = "ga",
    max_epochs: int = 20,
    dtype=torch.float32,
    progress=None,
    **solver_kw,
) -> MissionSolution:
    """Chain one-epoch plans along +x: the finals of epoch k start epoch k+1 and the corridor
    shifts by one cell per epoch, until each swarm's centroid x reaches goal_x ([S] or a float).
    The jammer stays where it is. Swarms that arrived drop out of the batch."""
    radio = radio or RadioConfig.preset("standard")
    geometry = geometry or GeometryConfig()
    cur = torch.as_tensor(starts, dtype=dtype).clone()
    s, n = cur.shape[:2]
    jam = torch.as_tensor(jammer, dtype=dtype).expand(s, 2)
    goal = torch.as_tensor(goal_x, dtype=dtype).expand(s)
    tt = geometry.timeslots
    nan = float("nan")
    traj = torch.full((s, max_epochs, tt, n, 2), nan, dtype=dtype)
    nulls = torch.full((s, max_epochs, tt, n), nan, dtype=dtype)
    fit, ca, cm = (torch.full((s, max_epochs), nan, dtype=dtype) for _ in range(3))
    feas = torch.zeros(s, max_epochs, dtype=torch.bool)
    epochs = torch.zeros(s, dtype=torch.long)
    history = []
    for e in range(max_epochs):
        active = (cur.mean(1)[:, 0] < goal).nonzero().squeeze(-1)
        if active.numel() == 0:
            break
        shift = e * geometry.corridor_shift_m
        prob = EpochProblem(
            cur[active],
            jam[active],
            rule,
            radio,
            geometry,
            target_cell=geometry.target_cell.shifted(shift),
            **_problem_kw(solver_kw),
        )
        kw = {k: v for k, v in solver_kw.items() if k not in ("continuous_rule3", "links")}
        if algorithm in PLANNERS:
            kw["cfg"] = cfg
        sol = solve_epoch(algorithm, prob, generator=generator, dtype=dtype, **kw)
        traj[active, e] = sol.trajectory
        nulls[active, e] = sol.nulls
        fit[active, e], ca[active, e], cm[active, e] = sol.score.fitness, sol.score.c_avg, sol.score.c_min
        feas[active, e] = sol.score.feasible
        epochs[active] += 1
        cur[active] = sol.finals
        history.append(sol.ga.history if sol.ga is not None else None)
        if progress is not None:
            progress(e + 1, max_epochs)
    reached = cur.mean(1)[:, 0] >= goal
    used = int(epochs.max()) if s else 0
    return MissionSolution(
        traj[:, :used],
        nulls[:, :used],
        fit[:, :used],
        ca[:, :used],
        cm[:, :used],
        feas[:, :used],
        epochs,
        reached,
        torch.zeros(s, dtype=dtype),
        history,
    )


def _problem_kw(kw):
    return {k: kw[k] for k in ("continuous_rule3", "links") if k in kw}


def adaptive(
    starts,
    jammer,
    target,
    rule: int = 1,
    radio: RadioConfig | None = None,
    geometry: GeometryConfig | None = None,
    cfg: GAConfig = GAConfig(),
    *,
    generator: torch.Generator,
    max_epochs: int = 20,
    dtype=torch.float32,
    **kw,
) -> MissionSolution:
    """Adaptive Movement Model: rotate starts, jammer and target about the swarm's centre of mass
    so the target lies along +x, fly the mission there until the centroid reaches the target's
    x, and rotate the plan back. starts [S, N, 2] (e.g. ``scenarios.sample_disc``), jammer and
    target [S, 2]. The nulls are rotated back too (they point at the jammer in both frames)."""
    starts = torch.as_tensor(starts, dtype=dtype)
    s = starts.shape[0]
    jam = torch.as_tensor(jammer, dtype=dtype).expand(s, 2)
    tgt = torch.as_tensor(target, dtype=dtype).expand(s, 2)
    frame = AdaptiveFrame.from_target(starts, tgt)
    m = mission(
        frame.to_frame(starts),
        frame.to_frame(jam),
        frame.to_frame(tgt)[:, 0],
        rule,
        radio,
        geometry,
        cfg,
        generator=generator,
        max_epochs=max_epochs,
        dtype=dtype,
        **kw,
    )
    m.trajectory = frame.from_frame(m.trajectory)
    m.nulls = m.nulls + frame.angle_deg.view(s, 1, 1, 1)
    m.angle_deg = frame.angle_deg
    return m
