import itertools

import pytest
import torch

from uavswarm import RadioConfig
from uavswarm.physics.geometry import AdaptiveFrame, GeometryConfig, check_collisions, speed_violations
from uavswarm.planners.cmaes import CMAESConfig
from uavswarm.planners.ga import GAConfig, GeneSpace, crossover, evolve, mutate, tournament
from uavswarm.planners.scenarios import (
    adaptive,
    exhaustive_discrete,
    mission,
    null_to_jammer,
    progressing,
    random_finals,
    solve_epoch,
    static_antenna,
    static_formation,
)
from uavswarm.problems.epoch import EpochProblem, Score, score_finals
from uavswarm.problems.inputs import FORMATIONS, discrete_runs, sample_disc

SMALL = GAConfig(population=30, generations=25)


def gen(seed=0):
    return torch.Generator().manual_seed(seed)


def some_runs(k, seed=0):
    starts, jam = discrete_runs()
    idx = torch.randperm(starts.shape[0], generator=gen(seed))[:k]
    return starts[idx], jam[idx]


# ---------------------------------------------------------------------------- operators


def test_tournament_picks_the_best_of_its_draws():
    key = torch.tensor([[1.0, 5.0, 3.0, 2.0, 4.0]])
    assert torch.all(tournament(key, 200, 50, gen()) == 1)  # 200 draws over 5: the best is always drawn
    w = tournament(key, 1, 10000, gen())  # size 1: uniform
    counts = torch.bincount(w[0], minlength=5).float() / 10000
    assert torch.allclose(counts, torch.full((5,), 0.2), atol=0.02)


@pytest.mark.parametrize("kind", ["swap", "sbx", "blend"])
def test_crossover_properties(kind):
    g = gen(1)
    a = torch.rand(4, 500, 6, generator=g, dtype=torch.float64)
    b = torch.rand(4, 500, 6, generator=g, dtype=torch.float64)
    cfg = GAConfig(crossover=kind, cxpb=1.0)
    c1, c2 = crossover(a, b, cfg, gen(2))
    if kind in ("swap", "sbx"):
        assert torch.allclose(c1 + c2, a + b)  # genes exchanged / spread symmetrically about the mean
    if kind == "swap":
        assert torch.all((c1 == a) | (c1 == b))
        assert 0.45 < (c1 == b).double().mean() < 0.55  # swap_prob 0.5
    if kind == "sbx":
        beta = (c2 - c1).abs() / (b - a).abs()
        # SBX spread factor: P(beta <= 1) = 1/2, and for eta = 15, P(beta <= 1.1) = 1 - 0.5 / 1.1^16
        assert (beta <= 1).double().mean().item() == pytest.approx(0.5, abs=0.02)
        assert (beta <= 1.1).double().mean().item() == pytest.approx(1 - 0.5 / 1.1**16, abs=0.02)
    if kind == "blend":
        lo, hi = torch.minimum(a, b), torch.maximum(a, b)
        d = (hi - lo) * 0.5
        assert torch.all((c1 >= lo - d - 1e-12) & (c1 <= hi + d + 1e-12))
    none1, none2 = crossover(a, b, cfg.replace(cxpb=0.0), gen(2))
    assert torch.equal(none1, a) and torch.equal(none2, b)


def test_mutation_stays_in_bounds_and_on_the_grid():
    space = GeneSpace(torch.tensor([60.0, 0.0]), torch.tensor([120.0, 60.0]), step=torch.tensor([20.0, 20.0]))
    genes = space.sample((3, 1000), gen(), torch.float32, "cpu")
    assert set(genes[..., 0].unique().tolist()) == {60.0, 80.0, 100.0, 120.0}
    for kind in ("resample", "gaussian"):
        out = space.repair(mutate(genes, space, GAConfig(mutation=kind, mutpb=1.0, gene_mutpb=1.0), gen(3)))
        assert set(out[..., 1].unique().tolist()) <= {0.0, 20.0, 40.0, 60.0}
        assert (out != genes).any()


def test_feasible_always_outranks_infeasible():
    # a synthetic problem: fitness = gene, but genes above 0.5 are infeasible
    space = GeneSpace(torch.zeros(1), torch.ones(1))

    def evaluate(g):
        f = g[..., 0]
        feas = f <= 0.5
        return Score(f, f, f, feas, torch.clamp_min(f - 0.5, 0.0))

    res = evolve(evaluate, space, GAConfig(population=20, generations=15), 6, generator=gen())
    assert torch.all(res.score.feasible) and torch.all(res.best_genes <= 0.5)
    assert torch.all(res.best_genes > 0.45)  # and it still climbs toward the boundary


@pytest.mark.parametrize("elitism", [0, 1, 3])
def test_elites_survive_every_generation(elitism):
    """With elitism k the k best of each generation enter the next unchanged, so the best-so-far
    genes are in the final population, and the population's best never drops; without it, a
    search that resamples every gene (mutpb = gene_mutpb = 1) loses its best."""
    space = GeneSpace(torch.zeros(3), torch.ones(3))

    def evaluate(g):
        f = -((g - 0.3) ** 2).sum(-1)
        z = torch.zeros_like(f)
        return Score(f, z, z, torch.ones_like(f, dtype=torch.bool), z)

    cfg = GAConfig(population=10, generations=25, mutpb=1.0, gene_mutpb=1.0, cxpb=0.0, elitism=elitism)
    pops = []
    res = evolve(lambda g: (pops.append(g.clone()), evaluate(g))[1], space, cfg, 16, generator=gen())
    kept = (res.population == res.best_genes.unsqueeze(1)).all(-1).any(-1)  # [S]
    if elitism:
        assert bool(kept.all())
        fin = evaluate(res.population).fitness  # the final population's k best are the k best ever
        assert torch.equal(fin.max(1).values, res.score.fitness)
    else:
        assert not bool(kept.all())
    assert res.history["best"].diff(dim=0).min() >= 0  # best-so-far, whatever the elitism


def test_early_stop_and_history():
    space = GeneSpace(torch.zeros(2), torch.ones(2))
    flat = lambda g: Score(
        *(torch.ones(g.shape[:2]),) * 3, torch.ones(g.shape[:2], dtype=torch.bool), torch.zeros(g.shape[:2])
    )  # noqa: E731
    res = evolve(flat, space, GAConfig(population=8, generations=40, early_stop_patience=3), 2, generator=gen())
    assert res.generations_run == 3
    assert res.history["best"].shape == (4, 2)
    res = evolve(flat, space, GAConfig(population=8, generations=5), 2, generator=gen())
    assert set(res.history) == {"best", "mean", "min", "std", "feasible"} and res.history["mean"].shape == (6, 2)
    assert res.evaluations == 2 * 8 * 6


@pytest.mark.parametrize("crossover_kind", ["swap", "sbx", "blend"])
@pytest.mark.parametrize("mutation_kind", ["resample", "gaussian"])
def test_every_operator_draws_from_the_given_generator_in_the_given_dtype(crossover_kind, mutation_kind):
    """Two runs with the same generator agree bit for bit whatever the global RNG did in between
    (every draw takes the generator); genes and history stay in the run's dtype whatever the
    initial population's; the history has one column per scene (half the scenes feasible here)."""
    space = GeneSpace(torch.zeros(3, dtype=torch.float64), torch.ones(3, dtype=torch.float64))

    def ev(g):  # scene 0 feasible only below 0.5 on gene 0, scene 1 always
        f = -(g - 0.3).pow(2).sum(-1)
        ok = torch.stack([g[0, :, 0] < 0.5, torch.ones_like(g[1, :, 0], dtype=torch.bool)])
        return Score(f, f, f, ok, (~ok).to(f.dtype))

    cfg = GAConfig(population=12, generations=6, crossover=crossover_kind, mutation=mutation_kind, mutpb=1.0)
    runs = []
    for noise in (1, 2):
        torch.manual_seed(noise)  # the global RNG in another state each time
        init = torch.rand(2, 12, 3, generator=gen(5), dtype=torch.float32)  # float32 into a float64 run
        runs.append(evolve(ev, space, cfg, 2, generator=gen(3), dtype=torch.float64, init=init))
    a, b = runs
    assert torch.equal(a.best_genes, b.best_genes) and torch.equal(a.population, b.population)
    assert a.best_genes.dtype == torch.float64 and a.population.dtype == torch.float64
    assert a.history["feasible"].shape == (7, 2) and a.history["feasible"].dtype == torch.float64
    assert bool((a.history["feasible"][:, 1] == 1.0).all()) and bool((a.history["feasible"][:, 0] < 1.0).any())


# ---------------------------------------------------------------------------- scenarios


def test_ga_finds_the_brute_force_optimum_of_two_uavs_on_a_grid():
    starts = torch.tensor([[[0.0, 0.0], [40.0, 60.0]], [[20.0, 20.0], [60.0, 0.0]], [[0.0, 60.0], [60.0, 60.0]]])
    jam = torch.tensor([[0.0, 500.0], [60.0, 500.0], [120.0, 500.0]])
    for rule in (1, 2, 3):
        prob = EpochProblem(starts, jam, rule)
        grid = prob.target_cell.grid(4)
        combos = torch.tensor(list(itertools.product(range(16), repeat=2)))
        cand = grid[combos].unsqueeze(0).expand(3, -1, -1, -1)  # all 256 plans of each scenario
        best = score_finals(prob, cand).rank_key().amax(dim=1)
        sol = progressing(prob, GAConfig(population=80, generations=80), generator=gen(rule), discrete=True)
        assert torch.allclose(sol.score.fitness, best, rtol=1e-6)
        assert torch.allclose(exhaustive_discrete(prob).score.fitness, best, rtol=1e-6)


def test_ga_gap_to_the_exhaustive_optimum_on_the_target_grid():
    # rule 2: on the target grid distinct points are 20 m apart, so the optimum is a proper
    # formation (under rule 1 it is a degenerate pile-up at one grid point; see the README)
    starts, jam = some_runs(6, seed=1)
    prob = EpochProblem(starts, jam, 2)
    ga = progressing(prob, GAConfig(), generator=gen(), discrete=True)
    best = exhaustive_discrete(prob)
    ratio = ga.score.fitness / best.score.fitness
    assert torch.all(ratio <= 1 + 1e-5)  # the exhaustive search is the true optimum
    assert ratio.mean() > 0.7  # released GA settings reach about 0.9 of it on average (README)


def test_ga_beats_null_to_jammer_in_static_antenna():
    pos = torch.tensor(list(FORMATIONS.values()))
    jam = torch.tensor([[30.0, 500.0], [90.0, 500.0], [0.0, 30.0], [500.0, 500.0]])
    for preset in ("standard", "released"):
        radio = RadioConfig.preset(preset)
        sol = static_antenna(pos, jam, radio, GAConfig(population=60, generations=40), generator=gen())
        from uavswarm import link_metrics

        base = link_metrics(pos, "jammer", jam, radio)
        assert torch.all(sol.fitness > base.fitness), preset
        assert torch.all(sol.nulls.abs() <= 180)


@pytest.mark.parametrize("rule", [2, 3])
def test_rules_2_and_3_results_satisfy_their_rule(rule):
    starts, jam = some_runs(12, seed=rule)
    prob = EpochProblem(starts, jam, rule)
    for discrete in (True, False):
        sol = progressing(prob, SMALL, generator=gen(), discrete=discrete)
        assert torch.all(sol.score.feasible)
        rep = check_collisions(sol.trajectory, rule)  # rule 3: continuous closest approach
        assert not bool(rep.violated.any())
        assert bool(prob.target_cell.contains(sol.finals).all())
        if rule == 3:
            assert not bool(check_collisions(sol.trajectory, 3, continuous=True).violated.any())


def test_seeded_runs_are_reproducible():
    starts, jam = some_runs(5)
    prob = EpochProblem(starts, jam, 2)
    a = progressing(prob, SMALL, generator=gen(7))
    b = progressing(prob, SMALL, generator=gen(7))
    c = progressing(prob, SMALL, generator=gen(8))
    assert torch.equal(a.finals, b.finals) and torch.equal(a.score.fitness, b.score.fitness)
    assert not torch.equal(a.finals, c.finals)


def test_baselines_share_the_interface_and_lose_to_the_ga():
    starts, jam = some_runs(10, seed=4)
    prob = EpochProblem(starts, jam, 1)
    ga = solve_epoch("ga", prob, generator=gen(), cfg=SMALL)
    n2j = solve_epoch("null_to_jammer", prob, generator=gen())
    rnd = solve_epoch("random", prob, generator=gen())
    rnd_nulls = random_finals(prob, generator=gen(), nulls="random")
    for sol in (ga, n2j, rnd, rnd_nulls):
        assert (
            sol.trajectory.shape == (10, 6, 4, 2) and sol.nulls.shape == (10, 6, 4) and sol.score.fitness.shape == (10,)
        )
    assert torch.allclose(n2j.finals, starts + torch.tensor([60.0, 0.0]))
    assert ga.score.fitness.mean() > n2j.score.fitness.mean()
    assert ga.score.fitness.mean() > rnd.score.fitness.mean()
    with pytest.raises(ValueError, match="unknown algorithm 'pso'"):
        solve_epoch("pso", prob, generator=gen())
    assert null_to_jammer(prob).algorithm == "null_to_jammer"


def test_per_timeslot_genes_respect_the_speed_limit():
    starts, jam = some_runs(6, seed=5)
    prob = EpochProblem(starts, jam, 3)
    sol = progressing(prob, SMALL, generator=gen(), per_timeslot=True)
    geo = GeometryConfig()
    assert not bool(speed_violations(sol.trajectory, geo.max_step_m + 1e-3).any())
    assert torch.equal(sol.trajectory[:, 0], starts)
    assert torch.all(sol.score.feasible)


def test_static_formation_modes():
    jam = torch.tensor([[30.0, 500.0], [100.0, 500.0]])
    both = static_formation(jam, generator=gen(), cfg=SMALL, rule=2)
    pos_only = static_formation(jam, generator=gen(), cfg=SMALL, rule=2, optimise_nulls=False)
    cell = GeometryConfig().start_cell
    for sol in (both, pos_only):
        assert bool(cell.contains(sol.positions).all()) and torch.all(sol.feasible)
        assert not bool(check_collisions(sol.positions.unsqueeze(1), 2).violated.any())
    from uavswarm import nulls_toward

    assert torch.allclose(pos_only.nulls, nulls_toward(pos_only.positions, jam))


def test_mission_chains_epochs_until_the_goal():
    starts, jam = some_runs(4, seed=6)
    m = mission(starts, jam, goal_x=250.0, rule=2, cfg=GAConfig(population=16, generations=8), generator=gen())
    assert torch.all(m.reached)
    e = int(m.epochs.max())
    assert m.trajectory.shape == (4, e, 6, 4, 2)
    for s in range(4):
        k = int(m.epochs[s])
        for ep in range(1, k):
            assert torch.equal(m.trajectory[s, ep, 0], m.trajectory[s, ep - 1, -1])  # finals start the next epoch
            finals = m.trajectory[s, ep, -1]
            assert bool(((finals[:, 0] >= 60 * (ep + 1) - 1e-4) & (finals[:, 0] <= 60 * (ep + 2) + 1e-4)).all())
        assert m.trajectory[s, k - 1, -1, :, 0].mean() >= 250.0
        assert torch.all(torch.isnan(m.fitness[s, k:])) and torch.all(m.feasible[s, :k])


def test_adaptive_rotation_round_trip_and_heading():
    starts = sample_disc(5, generator=gen(9), dtype=torch.float64)
    target = torch.tensor(
        [[-300.0, 250.0], [30.0, -400.0], [500.0, 30.0], [-200.0, -200.0], [30.0, 420.0]], dtype=torch.float64
    )
    jam = torch.tensor([[0.0, 500.0]], dtype=torch.float64).expand(5, 2)
    m = adaptive(
        starts, jam, target, rule=2, cfg=GAConfig(population=16, generations=6), generator=gen(), dtype=torch.float64
    )
    com = starts.mean(1)
    d = target - com
    assert torch.allclose(m.angle_deg, torch.rad2deg(torch.atan2(d[:, 1], d[:, 0])))
    assert torch.allclose(m.trajectory[:, 0, 0], starts, atol=1e-9)  # rotated back exactly onto the starts
    for s in range(5):
        k = int(m.epochs[s])
        end = m.trajectory[s, k - 1, -1].mean(0)
        unit = d[s] / d[s].norm()
        assert (
            torch.dot(end - com[s], unit) >= d[s].norm() - 1e-6
        )  # the centroid went past the target along its heading
    frame = AdaptiveFrame.from_target(starts, target)
    pts = torch.rand(5, 3, 6, 4, 2, generator=gen(), dtype=torch.float64) * 100
    assert torch.allclose(frame.from_frame(frame.to_frame(pts)), pts, atol=1e-12)


def test_a_search_seeded_with_given_finals_polishes_them_and_never_returns_less():
    """progressing(seed_finals=...) starts from the given plans instead of the formation plan:
    with a budget of one generation the result is at least that plan's fitness on every scene
    (the seed is an elite), and a plan of the wrong shape is refused by name."""
    from uavswarm.planners.scenarios import progressing

    g = torch.Generator().manual_seed(5)
    starts = torch.tensor(FORMATIONS[next(iter(FORMATIONS))]).expand(6, 4, 2).clone()
    jam = torch.stack([torch.linspace(0, 120, 6), torch.full((6,), 500.0)], -1)
    prob = EpochProblem(starts, jam, 1)
    seed = prob.target_cell.sample(6, 4, generator=g)
    got = progressing(
        prob, GAConfig(population=8, generations=1), generator=torch.Generator().manual_seed(0), seed_finals=seed
    )
    f_seed = score_finals(prob, seed).fitness
    assert bool((score_finals(prob, got.finals).fitness >= f_seed * (1 - 1e-6)).all())
    # a strong seed (the grid optimum, far beyond what 16 evaluations from scratch find) is kept
    best = exhaustive_discrete(prob).finals
    kept = progressing(
        prob, GAConfig(population=8, generations=1), generator=torch.Generator().manual_seed(0), seed_finals=best
    )
    f_best = score_finals(prob, best).fitness
    torch.testing.assert_close(score_finals(prob, kept.finals).fitness, f_best, rtol=1e-5, atol=0)
    # the named solvers: cmaes without a configuration runs CMA-ES's defaults
    sol = solve_epoch("cmaes", prob.subset(slice(0, 2)), generator=torch.Generator().manual_seed(0))
    assert sol.algorithm == "cmaes" and sol.finals.shape == (2, 4, 2)
    assert sol.ga.evaluations <= 2 * CMAESConfig().budget  # its default budget per scene
    with pytest.raises(ValueError, match=r"seed_finals must have shape \(6, 4, 2\)"):
        progressing(prob, GAConfig(population=8, generations=1), generator=torch.Generator(), seed_finals=seed[:, :3])


def test_mission_passes_the_solvers_settings_to_every_epoch():
    """The solver's keywords reach each epoch's plan: with discrete=True every epoch's finals lie on
    that epoch's target grid (multiples of 20 m, the cell shifted by 60 m per epoch)."""
    starts, jam = some_runs(2, seed=3)
    m = mission(
        starts, jam, goal_x=200.0, rule=1, cfg=GAConfig(population=8, generations=2), generator=gen(), discrete=True
    )
    for s in range(2):
        for ep in range(int(m.epochs[s])):
            finals = m.trajectory[s, ep, -1]
            assert torch.allclose(finals, torch.round(finals / 20.0) * 20.0, atol=1e-4)
            assert bool(((finals[:, 0] >= 60 * (ep + 1) - 1e-4) & (finals[:, 0] <= 60 * (ep + 2) + 1e-4)).all())


def test_the_adaptive_heading_and_the_gene_box_are_in_the_runs_dtype():
    """A target given as a list and a target cell whose bounds are no float32 numbers: the heading
    is atan2 of the float64 offset, and the finals' gene box is the cell's bounds in float64."""
    import math

    from uavswarm.physics.geometry import Cell
    from uavswarm.planners.scenarios import _finals_space

    starts = sample_disc(2, generator=gen(4), dtype=torch.float64)
    target = [[-300.3, 250.1], [40.7, -410.9]]
    jam = torch.tensor([[0.0, 500.0]], dtype=torch.float64).expand(2, 2)
    m = adaptive(
        starts, jam, target, rule=2, cfg=GAConfig(population=6, generations=1), generator=gen(), dtype=torch.float64
    )
    com = starts.mean(1)
    want = [math.degrees(math.atan2(t[1] - float(c[1]), t[0] - float(c[0]))) for t, c in zip(target, com)]
    assert m.angle_deg.tolist() == pytest.approx(want, rel=1e-12, abs=1e-12)
    cell = Cell(60.1, 120.3, 0.1, 60.3)
    prob = EpochProblem(starts[:, :4], jam, 2, target_cell=cell)
    space = _finals_space(prob, False, torch.float64, None)
    assert space.low.dtype == torch.float64 and space.low[:2].tolist() == [60.1, 0.1]
    assert space.high[:2].tolist() == [120.3, 60.3]
