"""CMA-ES against known optima, the differentiable kernel against finite differences, and the
planners (CMA-ES, the hybrid, gradient ascent) against the GA on the swarm problem."""

import dataclasses
import itertools
import math

import pytest
import torch

from uavswarm import RadioConfig, link_metrics
from uavswarm.physics.geometry import check_collisions, interpolate, keep_formation
from uavswarm.planners.cmaes import CMAESConfig, cmaes, reflect
from uavswarm.planners.ga import GAConfig, GeneSpace
from uavswarm.planners.gradient import GradientConfig, gradient_plan
from uavswarm.planners.optimize import HybridConfig, optimize, planner_from_dict, planner_to_dict
from uavswarm.planners.scenarios import progressing
from uavswarm.problems.epoch import EpochProblem, Score, score_finals
from uavswarm.problems.inputs import default_test_inputs_path, load_paper_test_inputs
from uavswarm.workflows.algorithms.cmaes import Params

N = 8
D64 = torch.float64


def quadratic(kind: str, xopt: torch.Tensor, record=None):
    q, _ = torch.linalg.qr(torch.randn(N, N, dtype=D64, generator=torch.Generator().manual_seed(1)))
    scales = 1e6 ** (torch.arange(N, dtype=D64) / (N - 1))  # condition number 1e6

    def ev(g):
        if record is not None:
            record.append(g.detach().clone())
        d = g.double() - xopt
        f = (scales * (d @ q.T) ** 2).sum(-1) if kind == "ellipsoid" else (d * d).sum(-1)
        z = torch.zeros_like(f)
        return Score(-f, z, z, torch.ones_like(f, dtype=torch.bool), z)

    return ev


def generations_to(res, target=1e-8) -> torch.Tensor:
    best = -res.history["best"]  # [generations + 1, S]
    reached = best < target
    assert bool(reached[-1].all()), f"not every run reached {target}: {best[-1].tolist()}"
    return reached.double().argmax(0)


def test_cmaes_strategy_parameters_are_hansens_defaults():
    """The learning rates and damping of Hansen's tutorial (arXiv:1604.00772, Table 1) for
    n = 10, lambda = 10: mu = 5, mu_eff = 3.1673 (pycma gives the same mu_eff, c_c and c_1),
    c_sigma = (mu_eff + 2) / (n + mu_eff + 5), d_sigma = 1 + 2 max(0, sqrt((mu_eff - 1) / (n + 1))
    - 1) + c_sigma, c_c = (4 + mu_eff / n) / (n + 4 + 2 mu_eff / n), c_1 = 2 / ((n + 1.3)^2 +
    mu_eff), c_mu = min(1 - c_1, 2 (mu_eff - 2 + 1 / mu_eff) / ((n + 2)^2 + mu_eff))."""
    from uavswarm.planners.cmaes import _State

    st = _State(torch.zeros(1, 10, dtype=D64), torch.ones(1, dtype=D64), 10)
    assert st.mu == 5
    assert st.mueff == pytest.approx(3.1672992814107017, rel=1e-12)
    assert st.cs == pytest.approx(0.28442858794636744, rel=1e-12)
    assert st.ds == pytest.approx(1.2844285879463675, rel=1e-12)
    assert st.cc == pytest.approx(0.29499038303562225, rel=1e-12)
    assert st.c1 == pytest.approx(0.015283824524751714, rel=1e-12)
    assert st.cmu == pytest.approx(0.02015428276120837, rel=1e-12)
    assert st.chin == pytest.approx(math.sqrt(10) * (1 - 1 / 40 + 1 / 2100), rel=1e-12)
    assert st.w.sum().item() == pytest.approx(1.0) and bool((st.w.diff() < 0).all())


@pytest.mark.parametrize("scale", [0.3, 30.0])  # hsig 1, and 0 (a step far beyond the expected length)
def test_one_cmaes_update_is_hansens_equations(scale):
    """One generation of the (non-active) update from C = I and zero paths against Hansen's
    tutorial written out in numpy: the mean, both evolution paths, the hsig switch, the
    covariance (rank-one, rank-mu and the decay with its (1 - hsig) term) and the step size."""
    import numpy as np

    from uavswarm.planners.cmaes import _State

    n, lam = 4, 8
    g = torch.Generator().manual_seed(3)
    mean0 = torch.rand(2, n, generator=g, dtype=D64)
    st = _State(mean0, torch.full((2,), 0.5, dtype=D64), lam)
    y = torch.randn(2, lam, n, generator=g, dtype=D64) * scale + scale  # biased steps: a long path when large
    order = torch.stack([torch.randperm(lam, generator=g) for _ in range(2)])
    st.update(y, order)
    mu = lam // 2
    w = np.log((lam + 1) / 2) - np.log(np.arange(1, mu + 1))
    w = w / w.sum()
    me = 1 / (w**2).sum()
    cs = (me + 2) / (n + me + 5)
    ds = 1 + 2 * max(0.0, np.sqrt((me - 1) / (n + 1)) - 1) + cs
    cc = (4 + me / n) / (n + 4 + 2 * me / n)
    c1 = 2 / ((n + 1.3) ** 2 + me)
    cmu = min(1 - c1, 2 * (me - 2 + 1 / me) / ((n + 2) ** 2 + me))
    chin = np.sqrt(n) * (1 - 1 / (4 * n) + 1 / (21 * n * n))
    hs = []
    for k in range(2):
        ys = y[k].numpy()[order[k].numpy()[:mu]]
        yw = w @ ys
        np.testing.assert_allclose(st.mean[k].numpy(), mean0[k].numpy() + 0.5 * yw, rtol=1e-12)
        ps = np.sqrt(cs * (2 - cs) * me) * yw  # C^(-1/2) = I
        np.testing.assert_allclose(st.ps[k].numpy(), ps, rtol=1e-12)
        h = float(np.linalg.norm(ps) / np.sqrt(1 - (1 - cs) ** 2) / chin < 1.4 + 2 / (n + 1))
        hs.append(h)
        pc = h * np.sqrt(cc * (2 - cc) * me) * yw
        np.testing.assert_allclose(st.pc[k].numpy(), pc, rtol=1e-12, atol=1e-15)
        c = (1 - c1 - cmu + (1 - h) * c1 * cc * (2 - cc)) * np.eye(n) + c1 * np.outer(pc, pc)
        c += cmu * sum(wi * np.outer(yi, yi) for wi, yi in zip(w, ys))
        np.testing.assert_allclose(st.C[k].numpy(), c, rtol=1e-10, atol=1e-14)
        sigma = 0.5 * min(np.exp((cs / ds) * (np.linalg.norm(ps) / chin - 1)), 1e6)  # the factor capped at 1e6
        assert float(st.sigma[k]) == pytest.approx(sigma, rel=1e-12)
    assert hs == ([1.0, 1.0] if scale < 1 else [0.0, 0.0])  # both branches of hsig are covered


def test_cmaes_takes_a_box_per_scenario():
    """GeneSpace bounds [S, G]: each scenario searches its own box. The sphere's optimum at 1 lies
    inside the first scenario's box [-5, 5]^8 and outside the second's [2, 5]^8, whose best point
    is then the corner at 2 (every gene on its lower bound): CMA-ES ends within 1e-6 of each."""
    low = torch.tensor([[-5.0] * N, [2.0] * N], dtype=D64)
    space = GeneSpace(low, torch.full((2, N), 5.0, dtype=D64))
    res = cmaes(
        quadratic("sphere", torch.full((N,), 1.0, dtype=D64)),
        space,
        CMAESConfig(budget=3000, restarts="none", sigma0=0.3),
        2,
        generator=torch.Generator().manual_seed(0),
        dtype=D64,
    )
    assert torch.allclose(res.best_genes, torch.tensor([[1.0] * N, [2.0] * N], dtype=D64), atol=1e-6)


def test_cmaes_reaches_1e_8_on_the_sphere_and_a_rotated_ellipsoid_in_8_d():
    """Default CMA-ES (lambda = 10 in 8-D) from sigma0 = 3 in [-5, 5]^8, 16 independent runs in one
    batch. Expected: the sphere converges linearly in about 100-140 generations (about 0.15 n
    decades per n evaluations), the rotated ellipsoid of condition 1e6 needs the covariance
    learnt first (of the order of n^2 generations more): measured 109-133 and 413-587."""
    space = GeneSpace(torch.full((N,), -5.0, dtype=D64), torch.full((N,), 5.0, dtype=D64))
    xopt = torch.full((N,), 1.0, dtype=D64)
    cfg = dict(restarts="none", sigma0=0.3)
    sph = cmaes(
        quadratic("sphere", xopt),
        space,
        CMAESConfig(budget=3000, **cfg),
        16,
        generator=torch.Generator().manual_seed(0),
        dtype=D64,
    )
    ell = cmaes(
        quadratic("ellipsoid", xopt),
        space,
        CMAESConfig(budget=12000, **cfg),
        16,
        generator=torch.Generator().manual_seed(0),
        dtype=D64,
    )
    gs, ge = generations_to(sph), generations_to(ell)
    assert 60 <= int(gs.min()) and int(gs.max()) <= 200, gs.tolist()
    assert int(ge.min()) > int(gs.max()) and int(ge.max()) <= 900, ge.tolist()
    assert sph.evaluations == 16 * (1 + sph.generations_run * 10)
    # the active covariance update learns the ellipsoid's shape faster (measured 296-518 generations)
    act = cmaes(
        quadratic("ellipsoid", xopt),
        space,
        CMAESConfig(budget=12000, active=True, **cfg),
        16,
        generator=torch.Generator().manual_seed(0),
        dtype=D64,
    )
    ga_ = generations_to(act)
    assert float(ga_.double().mean()) < 0.9 * float(ge.double().mean()), (ga_.tolist(), ge.tolist())


def test_ipop_restarts_pay_on_a_shifted_rastrigin():
    """restarts="ipop": three searches in a row (lambda 10, 20, 40, as many generations each, the
    best kept); on the 8-D Rastrigin function shifted off the box's centre (10^8 local optima) its
    larger populations find far better optima than one search or local restarts at 10,000
    evaluations, within the budget."""
    xopt = torch.rand(32, 1, N, generator=torch.Generator().manual_seed(5), dtype=D64) * 6 - 3

    def rastrigin(g):
        x = g.double() - xopt
        f = 10 * N + (x * x - 10 * torch.cos(2 * math.pi * x)).sum(-1)
        z = torch.zeros_like(f)
        return Score(-f, z, z, torch.ones_like(f, dtype=torch.bool), z)

    space = GeneSpace(torch.full((N,), -5.12, dtype=D64), torch.full((N,), 5.12, dtype=D64))
    got = {}
    for r in ("none", "local", "ipop"):
        cfg = CMAESConfig(budget=10_000, restarts=r, sigma0=0.3)
        res = cmaes(rastrigin, space, cfg, 32, generator=torch.Generator().manual_seed(0), dtype=D64)
        assert res.evaluations <= 32 * 10_000 and res.generations_run == cfg.generations(N)
        got[r] = float(-res.score.fitness.mean())
        if r == "ipop":
            assert bool((res.extras["restarts"] == 2).all())
    assert got["ipop"] < 0.5 * min(got["none"], got["local"]), got


def test_bounds_are_a_reflection_and_an_optimum_on_a_bound_is_reached():
    lo, hi = torch.full((N,), -5.0, dtype=D64), torch.full((N,), 5.0, dtype=D64)
    x = torch.tensor([-5.0, 5.0, 6.0, -7.0, 16.0, 0.5, -15.5, 25.0], dtype=D64)
    assert reflect(x, lo, hi).tolist() == [-5.0, 5.0, 4.0, -3.0, -4.0, 0.5, 4.5, 5.0]
    xopt = torch.tensor([5.0, -5.0, 5.0, -5.0, 0.0, 1.0, 2.0, 3.0], dtype=D64)  # half on the bounds
    seen = []
    res = cmaes(
        quadratic("sphere", xopt, seen),
        GeneSpace(lo, hi),
        CMAESConfig(budget=3000, restarts="none", sigma0=0.3),
        8,
        generator=torch.Generator().manual_seed(2),
        dtype=D64,
    )
    assert bool((-res.score.fitness < 1e-8).all())
    allx = torch.cat([s.reshape(-1, N) for s in seen])
    assert bool(((allx >= lo) & (allx <= hi)).all())  # every candidate evaluated inside the box


def scenes(k=30):
    starts, jam = load_paper_test_inputs(default_test_inputs_path())
    return starts[:k], jam[:k]


@pytest.mark.parametrize("rule", [1, 2, 3])
def test_the_hybrid_beats_the_ga_at_the_same_budget(rule):
    starts, jam = scenes()
    prob = EpochProblem(starts, jam, rule)
    hybrid = HybridConfig()
    assert hybrid.budget == GAConfig().population * (GAConfig().generations + 1)  # 2,550 evaluations each
    ga = progressing(prob, GAConfig(), generator=torch.Generator().manual_seed(0))
    hy = progressing(prob, hybrid, generator=torch.Generator().manual_seed(0))
    kept = score_finals(prob, keep_formation(starts, prob.target_cell, 60.0))
    assert bool(hy.score.feasible.all())
    assert not bool(check_collisions(interpolate(starts, hy.finals), rule, continuous=True).violated.any())
    assert bool((hy.score.fitness >= kept.fitness * (1 - 1e-5)).all())  # never below the formation plan
    assert float(hy.score.fitness.double().mean()) > 1.3 * float(ga.score.fitness.double().mean())
    assert float((hy.score.fitness > ga.score.fitness).double().mean()) > 0.8
    again = progressing(prob, hybrid, generator=torch.Generator().manual_seed(0))
    assert torch.equal(again.finals, hy.finals)  # the generator makes it reproducible


@pytest.mark.parametrize("rule", [2, 3])
def test_a_planner_scoring_through_the_repair_returns_the_repair_of_its_best_and_beats_the_ga(rule):
    """HybridConfig(repair=k) scores every candidate as the safety layer's repair of it (k
    push-apart rounds, no fallback): the plan returned is exactly the repair of the best genes,
    its score that plan's, feasible by the continuous check and never below the formation plan;
    the repair of a plan is the same alone as inside a batch (bit for bit: the search's score is
    the returned plan's); and with ``algo=cmaes``'s settings (at about the GA's wall time, fewer
    evaluations) it finds far more than the GA at 2,550 and than the same planner without the repair."""
    from uavswarm.problems.epoch import repair_plan

    starts, jam = scenes(20)
    prob = EpochProblem(starts, jam, rule)
    cfg = Params().planner_config(rule)  # algo=cmaes's: rule 2, 1,200 evaluations, 15 rounds; rule 3, 500, 40
    assert cfg.repair > 0 and cfg.budget <= 1200
    rep = progressing(prob, cfg, generator=torch.Generator().manual_seed(0))
    bare = progressing(prob, dataclasses.replace(cfg, repair=0), generator=torch.Generator().manual_seed(0))
    ga = progressing(prob, GAConfig(), generator=torch.Generator().manual_seed(0))
    genes = rep.ga.best_genes.view(20, 4, 2)
    fixed = repair_plan(prob, genes, iterations=cfg.repair, blend_steps=0)
    assert torch.allclose(rep.finals, fixed, rtol=0, atol=1e-4)  # (the trajectory's last timeslot, rounded)
    assert torch.allclose(rep.score.fitness, score_finals(prob, fixed).fitness, rtol=1e-5)
    assert bool(rep.score.feasible.all())
    assert not bool(
        check_collisions(interpolate(starts.double(), rep.finals.double()), rule, continuous=True).violated.any()
    )
    kept = score_finals(prob, keep_formation(starts, prob.target_cell, 60.0))
    assert bool((rep.score.fitness >= kept.fitness * (1 - 1e-5)).all())
    cands = prob.target_cell.sample(20 * 16, 4, generator=torch.Generator().manual_seed(1)).view(20, 16, 4, 2)
    batch = repair_plan(prob, cands, iterations=40, blend_steps=0)
    alone = torch.stack(
        [repair_plan(prob, cands[:, j : j + 1], iterations=40, blend_steps=0)[:, 0] for j in range(16)], 1
    )
    assert torch.equal(batch, alone)
    f_rep, f_ga, f_bare = (float(x.score.fitness.double().mean()) for x in (rep, ga, bare))
    assert f_rep > 2.0 * f_ga and f_rep > 2.0 * f_bare
    assert float((rep.score.fitness > ga.score.fitness).double().mean()) > 0.8


def test_the_planners_repair_leaves_rule_1_and_the_grid_alone():
    """Rule 1 has nothing to repair and grid finals would leave the grid: there a planner with
    repair=k plans exactly as with repair=0 (same generator, bit for bit)."""
    starts, jam = scenes(6)
    cma = CMAESConfig(budget=200, population=10)
    for rule, discrete in ((1, False), (2, True)):
        prob = EpochProblem(starts, jam, rule)
        a = progressing(
            prob, HybridConfig(stages=(cma,), repair=20), generator=torch.Generator().manual_seed(0), discrete=discrete
        )
        b = progressing(
            prob, HybridConfig(stages=(cma,)), generator=torch.Generator().manual_seed(0), discrete=discrete
        )
        assert torch.equal(a.finals, b.finals)
    with pytest.raises(ValueError, match="HybridConfig.repair must be an int >= 0"):
        HybridConfig(repair=-1)


def test_a_hybrid_s_cmaes_budget_follows_the_gene_count():
    """HybridConfig(budget_genes=8): a search over 8 genes (4 UAVs' finals) runs its CMA-ES stage
    at the budget given, bit for bit as without the option; over 16 genes (8 UAVs) at twice the
    evaluations, GA stages unchanged; bad values are refused by name."""
    from uavswarm.planners.optimize import scaled_stage

    cma = CMAESConfig(budget=200, population=10)
    ga = GAConfig(population=10, generations=3)
    assert scaled_stage(cma, 8, 16).budget == 400 and scaled_stage(cma, 8, 12).budget == 300
    assert scaled_stage(cma, 0, 16) == cma and scaled_stage(ga, 8, 16) == ga
    starts, jam = scenes(4)
    prob = EpochProblem(starts, jam, 3)
    a = progressing(prob, HybridConfig(stages=(ga, cma), budget_genes=8), generator=torch.Generator().manual_seed(0))
    b = progressing(prob, HybridConfig(stages=(ga, cma)), generator=torch.Generator().manual_seed(0))
    assert torch.equal(a.finals, b.finals) and a.ga.evaluations == b.ga.evaluations
    space = GeneSpace(torch.zeros(16), torch.ones(16))

    def sphere(g):
        f, z = (g - 0.3).pow(2).sum(-1), torch.zeros(g.shape[:-1])
        return Score(-f, z, z, torch.ones_like(f, dtype=torch.bool), z)

    r8 = optimize(sphere, space, HybridConfig(stages=(ga, cma)), 2, generator=torch.Generator().manual_seed(0))
    r16 = optimize(
        sphere, space, HybridConfig(stages=(ga, cma), budget_genes=8), 2, generator=torch.Generator().manual_seed(0)
    )
    # CMA-ES's generations (lambda = 10): 200 / 10 = 20 at the budget given, 40 at twice it; the GA's alike
    assert r16.generations_run - r8.generations_run == 20 and r16.evaluations > r8.evaluations
    with pytest.raises(ValueError, match="HybridConfig.budget_genes must be an int >= 0"):
        HybridConfig(budget_genes=-8)


@pytest.mark.parametrize("rule", [1, 2, 3])
def test_a_seeded_planner_is_never_below_the_grid_optimum_nor_a_pileup(rule):
    """HybridConfig(seeds=...): scene by scene the plan is at least the exact grid optimum, the
    formation plan and (rule 1, where a pile-up is legal) every pile-up on a grid point, by the
    scorer's rank key; and the seeds change nothing where the search beats them."""
    from uavswarm.planners.exhaustive import exhaustive_discrete

    starts, jam = scenes(6)
    prob = EpochProblem(starts, jam, rule)
    stages = (CMAESConfig(budget=150, population=10, sigma0=0.15),)
    repair = 0 if rule == 1 else 15
    seeded = HybridConfig(stages=stages, repair=repair, seeds=("grid", "pileup"), seed_polish=60)
    plain = HybridConfig(stages=stages, repair=repair)
    best = progressing(prob, seeded, generator=torch.Generator().manual_seed(0))
    bare = progressing(prob, plain, generator=torch.Generator().manual_seed(0))
    grid = exhaustive_discrete(prob)
    key = best.score.rank_key().double()
    tol = 1e-5 * key.abs()
    assert bool((key >= grid.score.rank_key().double() - tol).all())
    assert bool((key >= bare.score.rank_key().double() - tol).all())
    assert bool((key >= score_finals(prob, keep_formation(starts, prob.target_cell, 60.0)).rank_key() - tol).all())
    if rule == 1:  # the grid optimum of rule 1 is near a pile-up; a short search from the formation misses it
        points = prob.target_cell.grid(4)
        piles = score_finals(prob, points.view(1, 16, 1, 2).expand(6, 16, 4, 2)).rank_key().amax(1)
        assert bool((key >= piles - tol).all())
        assert float(bare.score.fitness.double().mean()) < float(grid.score.fitness.double().mean())
    else:
        assert bool(best.score.feasible.all())
    # the search runs as without seeds; a seed replaces its plan only where it ranks above it
    moved = (best.finals != bare.finals).flatten(1).any(1)
    assert bool((best.score.rank_key()[moved] > bare.score.rank_key()[moved]).all())
    with pytest.raises(ValueError, match="seeds .*continuous finals; not with discrete=True"):
        progressing(prob, seeded, generator=torch.Generator().manual_seed(0), discrete=True)
    with pytest.raises(ValueError, match=r"unknown seed\(s\) \['grdi'\]"):
        HybridConfig(seeds=("grdi",))
    with pytest.raises(ValueError, match="seeds names one twice"):
        HybridConfig(seeds=("grid", "grid"))
    with pytest.raises(ValueError, match="seed_polish must be an int >= 0"):
        HybridConfig(seeds=("grid",), seed_polish=-1)
    assert HybridConfig(seeds=["grid", "pileup"]).seeds == ("grid", "pileup")  # a list (YAML) becomes a tuple
    assert best.ga.extras["stages"] == ["cmaes"]  # the stages a hybrid ran, by name


def test_rendezvous_groups_are_the_pairs_the_swarm_less_one_and_the_swarm():
    from uavswarm.planners.seeds import rendezvous_groups

    assert rendezvous_groups(2) == [(0, 1)]
    assert len(rendezvous_groups(3)) == 3 + 1 and len(rendezvous_groups(4)) == 6 + 4 + 1  # N = 4: every group
    groups = rendezvous_groups(8)
    assert len(groups) == 28 + 8 + 1 and len(set(groups)) == len(groups)
    assert {len(g) for g in groups} == {2, 7, 8}


def test_the_best_planner_takes_the_rendezvous_seed_under_rule_2_only_and_the_chain_under_rules_2_3():
    from uavswarm.workflows.algorithms.best import Params as Best

    best = Best()
    cfgs = [best.planner_config(r) for r in (1, 2, 3)]
    assert [c.seeds for c in cfgs] == [
        ("grid", "pileup"),
        ("grid", "pileup", "rendezvous", "chain"),
        ("grid", "pileup", "chain"),
    ]
    assert [(c.seed_starts, c.seed_sigma, c.seed_polish) for c in cfgs] == [
        (1, 0.05, 500),
        (4, 0.003, 500),
        (4, 0.01, 500),
    ]
    assert Best(seed_starts=2, by_rule={}).planner_config(3).seed_starts == 2
    for bad, what in (
        ({"seed_starts": 0}, "seed_starts must be an int >= 1"),
        ({"seed_sigma": 0.0}, "seed_sigma must"),
    ):
        with pytest.raises(ValueError, match=what):
            Best(**bad, by_rule={})
    mine = Best(by_rule={"rule2": {"seeds": ["grid"]}, "rule3": {"seeds": ["rendezvous"]}})
    assert mine.planner_config(2).seeds == ("grid",) and mine.planner_config(3).seeds == ("rendezvous",)
    assert mine.by_rule["rule2"]["seeds"] == ("grid",)  # a YAML list becomes the tuple
    with pytest.raises(ValueError, match=r"by_rule.rule2.seeds: unknown seed\(s\) \['meet'\]"):
        Best(by_rule={"rule2": {"seeds": ["meet"]}})


def test_the_best_planner_runs_a_quarter_under_rule_1_and_four_times_four_under_rules_2_and_3():
    from uavswarm.workflows.algorithms.best import Params as Best
    from uavswarm.workflows.algorithms.cmaes import Params as Cmaes

    best, cma = Best(), Cmaes()
    cfgs = [best.planner_config(r) for r in (1, 2, 3)]
    assert [c.runs for c in cfgs] == [1, 4, 4]

    # rule 1: a quarter of algo=cmaes's CMA-ES evaluations, no GA warm start; rules 2-3: four
    # times its CMA-ES evaluations (rule 2 after its 300 GA ones)
    def cmaes_budgets(c):
        return [st.budget for st in (c.stages if isinstance(c, HybridConfig) else (c,)) if isinstance(st, CMAESConfig)]

    budgets = [cmaes_budgets(c) for c in cfgs]
    cma_budgets = [cmaes_budgets(cma.planner_config(r)) for r in (1, 2, 3)]
    assert budgets[0] == [b // 4 for b in cma_budgets[0]] == [500] and len(cfgs[0].stages) == 1
    assert cfgs[1].stages[0] == cma.planner_config(2).stages[0]  # the same GA
    assert budgets[1] == [4 * b for b in cma_budgets[1]] == [3600]
    assert budgets[2] == [4 * b for b in cma_budgets[2]] == [2000]
    assert Best(runs=2, by_rule={}).planner_config(2).runs == 2
    for bad in ({"runs": 0}, {"by_rule": {"rule3": {"runs": -1}}}):
        with pytest.raises(ValueError, match="HybridConfig.runs must be an int >= 1"):
            Best(**bad)


def test_the_rendezvous_seed_flies_its_members_through_one_point_and_keeps_the_cell():
    """With a score that pays only for two UAVs' closeness at a timeslot on the way (and -1e3
    for a final of theirs not 1 m inside the target cell or two under 20 m apart), the seed's plan brings a pair
    together at a mid-epoch timeslot, RENDEZVOUS_GAP_M apart across the jammer's bearing, its
    finals in the cell and 20 m apart; the other UAVs keep their formation."""
    from uavswarm.planners.seeds import RENDEZVOUS_GAP_M, rendezvous

    # UAVs 0 and 1 can meet at t = 2 with finals inside the cell (m in [24, 48] x [24, 36]);
    # UAV 2 cannot join them there (its box, x in [60, 84], misses theirs)
    starts = torch.tensor([[[0.0, 20.0], [0.0, 40.0], [60.0, 60.0]]], dtype=D64)
    prob = EpochProblem(starts, torch.tensor([[60.0, 500.0]], dtype=D64), 2)
    cell = prob.target_cell

    def score(sub, cand):  # [R, P, N, 2] -> closeness of UAVs 0 and 1 at t = 2, the finals' legality
        traj = interpolate(sub.starts.unsqueeze(1).expand_as(cand), cand, 6)  # [R, P, T, N, 2]
        gap = (traj[..., 2, 0, :] - traj[..., 2, 1, :]).norm(dim=-1)
        inside = cell.contains(cand[..., :2, :], atol=-1.0).all(-1)  # 1 m inside: no meeting made by the clip
        d = torch.cdist(cand, cand) + torch.eye(3, dtype=D64) * 1e9
        apart = d.flatten(-2).amin(-1) >= 20.0 - 1e-9
        return torch.where(inside & apart, -gap, torch.full_like(gap, -1e3))

    plan = rendezvous(prob, D64, torch.device("cpu"), score)  # [1, 1, 3, 2]
    assert plan.shape == (1, 1, 3, 2)
    fin = plan[0, 0]
    traj = interpolate(starts[0], fin, 6)
    # the meeting: RENDEZVOUS_GAP_M apart, across the bearing to the jammer
    gap = traj[2, 1] - traj[2, 0]
    assert abs(float(gap.norm()) - RENDEZVOUS_GAP_M) < 1e-9
    to_jammer = prob.jammer[0] - (traj[2, 0] + traj[2, 1]) / 2
    assert abs(float(gap @ to_jammer) / float(gap.norm() * to_jammer.norm())) < 1e-6
    # f_i = a (m + offset_i) - (a - 1) p_i with a = 5/2: the finals 1.5 x 20 m apart (plus the
    # offsets' 2.5 mm at most), in the cell
    assert abs(float((fin[0] - fin[1]).norm()) - 30.0) <= 2.5 * RENDEZVOUS_GAP_M + 1e-9
    assert bool(cell.contains(fin, atol=1e-9).all())
    kept = keep_formation(starts, cell, 60.0)[0]
    assert torch.equal(fin[2], kept[2])  # not a member: its formation final


def test_the_rendezvous_seed_lifts_the_released_rule_2_plans_and_is_blind_to_the_uavs_order():
    """Under radio=released (no distance floor) and rule 2, paths that cross at a timeslot on the
    way carry the epoch's mean: the best planner with the rendezvous seed is never below the one
    without it, scene by scene, and is far above it on average (the best row: 2.69e10 against
    1.20e9 on the authors' 100 scenes, docs/results.md). The seed's groups are closed under
    permutations and its meeting line follows the starts, so permuting the UAVs leaves its
    plan's fitness as it is."""
    from uavswarm.planners.scenarios import candidate_score
    from uavswarm.planners.seeds import rendezvous

    starts, jam = scenes(8)
    prob = EpochProblem(starts, jam, 2, radio=RadioConfig.preset("released"))
    stages = (CMAESConfig(budget=150, population=10, sigma0=0.15),)
    plain = HybridConfig(stages=stages, repair=15, seeds=("grid", "pileup"), seed_polish=60)
    met = dataclasses.replace(plain, seeds=("grid", "pileup", "rendezvous"))
    a = progressing(prob, plain, generator=torch.Generator().manual_seed(0))
    b = progressing(prob, met, generator=torch.Generator().manual_seed(0))
    assert bool(b.score.feasible.all())
    ka, kb = a.score.rank_key().double(), b.score.rank_key().double()
    assert bool((kb >= ka - 1e-5 * ka.abs()).all())
    assert float(b.score.fitness.double().mean()) > 10 * float(a.score.fitness.double().mean())

    score = candidate_score(15)

    cpu = torch.device("cpu")
    f = score(prob, rendezvous(prob, torch.float32, cpu, score))[:, 0].double()
    perm = torch.tensor([2, 0, 3, 1])
    swapped = dataclasses.replace(prob, starts=prob.starts[:, perm])
    g = score(swapped, rendezvous(swapped, torch.float32, cpu, score))[:, 0].double()
    assert torch.allclose(f, g, rtol=1e-3)


def test_chain_finals_put_neighbours_on_the_line_with_finals_just_far_enough_apart():
    """Two UAVs 15 m apart in x meeting at k = 3 of T = 6 (a = 5/3) on a line along x: their
    finals would be (a - 1) 15 = 10 m apart at a 0 gap, so the gap is the larger root of
    |a g - 10| = sep, g = (10 + sep) / a; the finals are then exactly sep apart, and at k the two
    are g apart on the line about the centre. Starts 45 m apart need no gap: 1 mm. At a = 1 (the
    finals on the line, rule 3) the gap is sep itself; with sep = 0 (rule 1) 1 mm."""
    from uavswarm.planners.seeds import RENDEZVOUS_GAP_M, chain_finals

    lo, hi = torch.tensor([-1e3, -1e3], dtype=D64), torch.tensor([1e3, 1e3], dtype=D64)
    u = torch.tensor([[1.0, 0.0]], dtype=D64)
    order = torch.tensor([0, 1]).view(1, 1, 1, 2)
    centre = torch.tensor([[[100.0, 30.0]]], dtype=D64)
    a, sep = torch.tensor([5.0 / 3.0], dtype=D64), 20.04
    for dx, gap in ((15.0, (10.0 + sep) / (5.0 / 3.0)), (45.0, RENDEZVOUS_GAP_M)):
        starts = torch.tensor([[[0.0, 0.0], [dx, 0.0]]], dtype=D64)
        f = chain_finals(starts, a, u, order, centre, sep, lo, hi)[0, 0, 0, 0]  # [N, 2]
        at = starts[0] + (f - starts[0]) / a  # positions at k
        assert torch.allclose(at[1] - at[0], torch.tensor([gap, 0.0], dtype=D64), atol=1e-9)
        assert torch.allclose(at.mean(0), centre[0, 0], atol=1e-9)
        if dx == 15.0:
            assert abs(float((f[1] - f[0]).norm()) - sep) < 1e-9
    starts = torch.tensor([[[0.0, 0.0], [15.0, 0.0]]], dtype=D64)
    ones = torch.ones(1, dtype=D64)
    f = chain_finals(starts, ones, u, order, centre, sep, lo, hi)[0, 0, 0, 0]
    assert torch.allclose(f[1] - f[0], torch.tensor([sep, 0.0], dtype=D64), atol=1e-9)
    f = chain_finals(starts, ones, u, order.flip(-1), centre, 0.0, lo, hi)[0, 0, 0, 0]  # UAV 1 first on the line
    assert torch.allclose(f[0] - f[1], torch.tensor([RENDEZVOUS_GAP_M, 0.0], dtype=D64), atol=1e-9)
    f = chain_finals(starts, ones, u, order, centre, sep, torch.tensor([95.0, 0.0], dtype=D64), hi)
    assert float(f[..., 0].min()) == 95.0  # clipped into the cell


def test_chain_finals_with_all_pairs_keep_every_pair_of_finals_apart():
    """Three UAVs on a line along x at k = 3 of T = 6 (a = 5/3), starts (0, 0), (0, 45), (0, 15),
    sep = 20.04 m. UAV 1 may stand 1 mm past UAV 0 (their finals are (a - 1) 45 = 30 m apart at
    a 0 gap). UAV 2's neighbour gap from UAV 1 is the larger root of |a g u - w| = sep with
    w = (0, -20): g = sqrt(sep^2 - 400) / a. Then UAV 2 is 0.76 m from UAV 0, and their finals
    only about 10 m apart (w = (0, 10)): the neighbour gaps leave that pair to the repair. With
    ``all_pairs`` UAV 2 stands where the pair with UAV 0 keeps sep too: |a x u - (0, 10)| = sep,
    x = sqrt(sep^2 - 100) / a. That pair's finals are then exactly sep apart, and no pair is
    nearer. Directions given per scene ([S, L, 2]) give the same finals as shared ones ([L, 2])."""
    from uavswarm.planners.seeds import RENDEZVOUS_GAP_M, chain_finals

    lo, hi = torch.tensor([-1e3, -1e3], dtype=D64), torch.tensor([1e3, 1e3], dtype=D64)
    u = torch.tensor([[1.0, 0.0]], dtype=D64)
    order = torch.tensor([0, 1, 2]).view(1, 1, 1, 3)
    centre = torch.tensor([[[100.0, 30.0]]], dtype=D64)
    a, sep = torch.tensor([5.0 / 3.0], dtype=D64), 20.04
    starts = torch.tensor([[[0.0, 0.0], [0.0, 45.0], [0.0, 15.0]]], dtype=D64)

    def places(f):  # positions along the line at k, from UAV 0
        at = starts[0] + (f - starts[0]) / a
        return at[:, 0] - at[0, 0]

    def dist(f, i, j):
        return float((f[i] - f[j]).norm())

    near = chain_finals(starts, a, u, order, centre, sep, lo, hi)[0, 0, 0, 0]
    g12 = math.sqrt(sep**2 - 400.0) / (5.0 / 3.0)
    assert torch.allclose(places(near), torch.tensor([0.0, RENDEZVOUS_GAP_M, RENDEZVOUS_GAP_M + g12], dtype=D64))
    assert abs(dist(near, 1, 2) - sep) < 1e-9 and dist(near, 0, 2) < 11.0
    full = chain_finals(starts, a, u, order, centre, sep, lo, hi, all_pairs=True)[0, 0, 0, 0]
    x2 = math.sqrt(sep**2 - 100.0) / (5.0 / 3.0)
    assert torch.allclose(places(full), torch.tensor([0.0, RENDEZVOUS_GAP_M, x2], dtype=D64), atol=1e-9)
    assert abs(dist(full, 0, 2) - sep) < 1e-9
    assert min(dist(full, i, j) for i, j in ((0, 1), (0, 2), (1, 2))) >= sep - 1e-9
    own = chain_finals(starts, a, u.unsqueeze(0), order, centre, sep, lo, hi, all_pairs=True)
    assert torch.equal(own[0, 0, 0, 0], full)


def test_meet_lines_up_a_swarm_that_passes_near_a_line_and_keeps_rule_2(monkeypatch):
    """A regressor lands metres from its teacher's plan: here the authors' scenes, each planned as
    a line across the jammer's bearing at k = 3 whose every pair of finals keeps rule 2
    (``chain_finals`` with all pairs, in the order of the UAVs with the shortest line), then every
    final moved 2 m at random. ``meet`` lines the
    swarm up again: its plan is feasible, never below the moved one, and the mean F at least 3x
    it. Against ``meet`` without its chains (no ``MEET_LINE_TURNS_DEG``, the meetings alone), it is
    never below on any scene and above on at least a quarter of them, and there its plan is a
    chain: the swarm on one line at a timeslot, every pair's finals 20 m apart without the repair."""
    from uavswarm.planners.scenarios import candidate_finals, candidate_score
    from uavswarm.planners.seeds import CHAIN_MARGIN, chain_finals, meet

    starts, jam = scenes(12)
    prob = EpochProblem(starts, jam, 2)
    s, n = starts.shape[:2]
    lo, hi = (torch.as_tensor(b, dtype=torch.float32) for b in prob.geometry.bounds(prob.target_cell))
    a = torch.full((s,), 5.0 / 3.0)
    c = torch.tensor([66.0, 30.0]).expand(s, 1, 2)
    bearing = jam.float() - c[:, 0]
    ang = torch.atan2(bearing[:, 1], bearing[:, 0]) + math.pi / 2
    u = torch.stack([ang.cos(), ang.sin()], -1).unsqueeze(1)  # [S, 1, 2]
    orders = torch.tensor(list(itertools.permutations(range(n)))).expand(s, 1, -1, n)
    sep = prob.radio.min_separation_m * (1.0 + CHAIN_MARGIN)
    lines = chain_finals(starts.float(), a, u, orders, c, sep, lo, hi, all_pairs=True)[:, 0, :, 0]  # [S, 24, N, 2]
    at = starts.float().unsqueeze(1) + (lines - starts.float().unsqueeze(1)) * 0.6  # at k: p + (f - p) / a
    span = torch.cdist(at, at).amax((-1, -2))  # the order with the shortest line at k
    line = lines[torch.arange(s), span.argmin(1)]
    moved = prob.target_cell.clip(line + 2.0 * torch.randn(line.shape, generator=torch.Generator().manual_seed(0)))
    out = meet(prob, moved, candidate_score(15))
    before = score_finals(prob, candidate_finals(prob, moved, 15))
    after = score_finals(prob, candidate_finals(prob, out, 15))
    assert bool(after.feasible.all())
    assert bool((after.rank_key().double() >= before.rank_key().double()).all())
    assert float(after.fitness.double().mean()) > 3.0 * float(before.fitness.double().mean())
    monkeypatch.setattr("uavswarm.planners.seeds.MEET_LINE_TURNS_DEG", ())
    alone = score_finals(prob, candidate_finals(prob, meet(prob, moved, candidate_score(15)), 15))
    assert bool((after.rank_key().double() >= alone.rank_key().double()).all())
    gain = (after.rank_key().double() > alone.rank_key().double()).nonzero().squeeze(1)
    assert len(gain) >= s // 4
    traj = interpolate(starts.float(), out, 6)  # [S, T, N, 2]
    for i in gain.tolist():
        assert any(float(torch.linalg.svdvals(traj[i, t] - traj[i, t].mean(0))[1]) < 1e-3 for t in range(1, 5))
        assert float(torch.pdist(out[i]).min()) >= prob.radio.min_separation_m


@pytest.mark.parametrize("rule", [2, 3])
def test_the_chain_seed_finds_the_line_of_the_rule_and_is_blind_to_the_uavs_order(rule):
    """The chain seed's best plan is a line of UAVs whose neighbours' finals keep the rule (under
    rule 3 the finals themselves on a line 20 m apart), feasible as the search scores it, and
    the best planner with it and four polished starts is never below the planner without it,
    scene by scene. Every order of the UAVs is searched, so permuting them leaves its best
    candidate's fitness as it is. 3-D problems have no chain."""
    from uavswarm.planners.scenarios import candidate_finals, candidate_score
    from uavswarm.planners.seeds import CHAIN_KEEP, chain

    starts, jam = scenes(6)
    prob = EpochProblem(starts, jam, rule)
    repair = 15 if rule == 2 else 40
    score = candidate_score(repair)
    cpu = torch.device("cpu")
    plans = chain(prob, torch.float32, cpu, score)
    assert plans.shape == (6, CHAIN_KEEP, 4, 2)
    keys = score(prob, plans)
    assert bool((keys[:, :-1] >= keys[:, 1:]).all())  # best first
    assert bool(score_finals(prob, candidate_finals(prob, plans[:, 0], repair)).feasible.all())
    # the best candidates no cell edge clips (the others are bent lines along an edge): on a line
    # at a timeslot k (under rule 3 the finals), neighbours' finals 20 m x 1.002 apart at least
    lo, hi = prob.target_cell.bounds(torch.float32)
    best = plans[:, 0]
    free = ((best > lo + 1e-4) & (best < hi - 1e-4)).flatten(1).all(1)
    assert int(free.sum()) >= 1
    traj = interpolate(prob.starts.unsqueeze(1), best.unsqueeze(1), 6)[:, 0]  # [S, T, N, 2]
    for i in free.nonzero().squeeze(1).tolist():
        at = traj[i] - traj[i].mean(1, keepdim=True)  # [T, N, 2]
        flat = torch.linalg.svdvals(at.double())[:, 1]  # the spread off the best line, per timeslot
        k = int(flat[1:].argmin()) + 1
        assert float(flat[k]) < 1e-3 and (rule == 2 or k == 5)
        d = torch.cdist(best[i], best[i])
        along = at[k] @ torch.linalg.svd(at[k].double())[2][0].float()  # positions along the line
        order = along.argsort()
        gaps = d[order[:-1], order[1:]]
        assert bool((gaps >= 20.04 - 1e-3).all())
        if rule == 3:  # exactly the separation: the tightest line
            assert torch.allclose(gaps, torch.full_like(gaps, 20.04), atol=1e-3)
    perm = torch.tensor([3, 1, 0, 2])
    swapped = dataclasses.replace(prob, starts=prob.starts[:, perm])
    g = score(swapped, chain(swapped, torch.float32, cpu, score))[:, 0].double()
    assert torch.allclose(keys[:, 0].double(), g, rtol=1e-3)
    stages = (CMAESConfig(budget=100, population=10, sigma0=0.15),)
    plain = HybridConfig(stages=stages, repair=repair, seeds=("grid", "pileup"), seed_polish=60)
    more = dataclasses.replace(plain, seeds=("grid", "pileup", "chain"), seed_starts=4, seed_sigma=0.01)
    a = progressing(prob, plain, generator=torch.Generator().manual_seed(0))
    b = progressing(prob, more, generator=torch.Generator().manual_seed(0))
    ka, kb = a.score.rank_key().double(), b.score.rank_key().double()
    assert bool((kb >= ka - 1e-5 * ka.abs()).all()) and bool(b.score.feasible.all())
    assert bool((kb >= keys[:, 0].double() * (1 - 1e-5)).all())  # never below the chain's best
    from uavswarm.physics.geometry import GeometryConfig

    s3 = torch.tensor([[[0.0, 0.0, 30.0], [30.0, 0.0, 40.0], [0.0, 30.0, 50.0], [30.0, 30.0, 60.0]]])
    up = EpochProblem(s3, torch.tensor([[60.0, 500.0, 40.0]]), rule, geometry=GeometryConfig(altitude_m=(30.0, 60.0)))
    with pytest.raises(ValueError, match="the chain seed lays the swarm on a line in the plane"):
        chain(up, torch.float32, cpu, score)


def test_the_multi_start_seed_polish_keeps_each_scenes_best_start():
    """seed_starts = K: the polish starts from each winning scene's K best seed candidates (one
    CMA-ES each, one batch) and keeps the best; at K = 1 it is the polish of the best seed alone,
    bit for bit, and at K > 1 never below it. The settings are checked by name and kept in the
    planner's dict only when they differ from the defaults (fingerprints of the data sets taught
    without them stay)."""
    from uavswarm.planners.optimize import planner_from_dict, planner_to_dict
    from uavswarm.planners.scenarios import _seed_candidates

    starts, jam = scenes(6)
    prob = EpochProblem(starts, jam, 2)
    stages = (CMAESConfig(budget=60, population=10, sigma0=0.15),)
    one = HybridConfig(stages=stages, repair=15, seeds=("grid", "pileup"), seed_polish=60)
    a = progressing(prob, one, generator=torch.Generator().manual_seed(0))
    b = progressing(prob, dataclasses.replace(one, seed_starts=1), generator=torch.Generator().manual_seed(0))
    assert torch.equal(a.finals, b.finals)
    four = dataclasses.replace(one, seed_starts=4)
    c = progressing(prob, four, generator=torch.Generator().manual_seed(0))
    bare = progressing(prob, HybridConfig(stages=stages, repair=15), generator=torch.Generator().manual_seed(0))
    _, keys = _seed_candidates(prob, four.seeds, 15, torch.float32, torch.device("cpu"))
    floor = torch.maximum(bare.score.rank_key(), keys.amax(1)).double()  # the search's plan, the best seed
    kc = c.score.rank_key().double()
    assert bool((kc >= floor - 1e-5 * floor.abs()).all())
    assert not torch.equal(c.finals, a.finals)  # other starts, other plans
    assert "seed_starts" not in planner_to_dict(one) and "seed_sigma" not in planner_to_dict(one)
    more = dataclasses.replace(one, seed_starts=4, seed_sigma=0.01)
    assert planner_from_dict(planner_to_dict(more)) == more
    with pytest.raises(ValueError, match="HybridConfig.seed_starts must be an int >= 1"):
        HybridConfig(seed_starts=0)
    with pytest.raises(ValueError, match="HybridConfig.seed_sigma must be a number > 0"):
        HybridConfig(seed_sigma=-0.1)


def test_meet_makes_a_near_pass_exact_and_refuses_rule_3():
    """Two UAVs whose straight paths pass 3 m apart at timeslot 2 (UAV 0: (0, 20) -> (90, 52.5),
    UAV 1: (0, 40) -> (90, 15); at t = 2 they are at (36, 33) and (36, 30)): ``meet`` moves both
    finals so that they meet there, at their mean (36, 31.5), RENDEZVOUS_GAP_M apart across the
    jammer's bearing, with f_i = 5/2 (m + o_i) - 3/2 p_i (30 m apart, in the cell). A pair 1 mm
    apart has the d0 link at t = 2, so F rises. Under rule 1 a pair whose finals are 3 m apart
    meets at the epoch's end instead; rule 3 forbids a meeting, and ``meet`` says so."""
    from uavswarm.planners.scenarios import candidate_finals, candidate_score
    from uavswarm.planners.seeds import RENDEZVOUS_GAP_M, meet

    starts = torch.tensor([[[0.0, 20.0], [0.0, 40.0]]], dtype=D64)
    jam = torch.tensor([[60.0, 500.0]], dtype=D64)
    prob = EpochProblem(starts, jam, 2)
    near = torch.tensor([[[90.0, 52.5], [90.0, 15.0]]], dtype=D64)
    traj = interpolate(starts[0], near[0], 6)
    assert abs(float((traj[2, 0] - traj[2, 1]).norm()) - 3.0) < 1e-9
    out = candidate_finals(prob, meet(prob, near, candidate_score(15)), 15)
    traj = interpolate(starts[0], out[0], 6)
    gap = traj[2, 1] - traj[2, 0]
    assert abs(float(gap.norm()) - RENDEZVOUS_GAP_M) < 1e-9
    mid = (traj[2, 0] + traj[2, 1]) / 2
    assert torch.allclose(mid, torch.tensor([36.0, 31.5], dtype=D64), atol=1e-9)
    assert abs(float(gap @ (jam[0] - mid)) / float(gap.norm() * (jam[0] - mid).norm())) < 1e-6
    assert abs(float((out[0, 0] - out[0, 1]).norm()) - 30.0) <= 2.5 * RENDEZVOUS_GAP_M + 1e-9
    before, after = score_finals(prob, near), score_finals(prob, out)
    assert bool(after.feasible.all()) and float(after.fitness[0]) > float(before.fitness[0])
    assert bool(prob.target_cell.contains(out[0], atol=1e-9).all())

    one = EpochProblem(starts, jam, 1)
    close = torch.tensor([[[90.0, 28.5], [90.0, 31.5]]], dtype=D64)  # 3 m apart at the end, nearest there
    end = meet(one, close, candidate_score(0))
    assert abs(float((end[0, 0] - end[0, 1]).norm()) - RENDEZVOUS_GAP_M) < 1e-9
    assert torch.allclose((end[0, 0] + end[0, 1]) / 2, torch.tensor([90.0, 30.0], dtype=D64), atol=1e-9)
    assert float(score_finals(one, end).fitness[0]) > float(score_finals(one, close).fitness[0])
    with pytest.raises(ValueError, match="meet: a meeting breaks rule 3; expected rule 1 or 2"):
        meet(EpochProblem(starts, jam, 3), near, candidate_score(15))


def test_meet_is_never_below_its_plan_and_blind_to_the_uavs_order():
    """On the authors' scenes under rule 2, from the exhaustive grid's plans (which pass UAVs
    near each other on the way): scene by scene ``meet`` ranks at least as its plan does, as
    the planner's score (repair included) ranks them, and is feasible; it lifts the mean; and
    permuting the UAVs permutes its plan (the groups are closed under permutations, the meeting
    line follows the starts), or where two candidates' F agree to float32's rounding, gives a
    plan of the same F."""
    from uavswarm.planners.exhaustive import exhaustive_discrete
    from uavswarm.planners.scenarios import candidate_finals, candidate_score
    from uavswarm.planners.seeds import meet

    starts, jam = scenes(12)
    prob = EpochProblem(starts, jam, 2)
    plan = exhaustive_discrete(prob).finals
    out = candidate_finals(prob, meet(prob, plan, candidate_score(15)), 15)
    a, b = score_finals(prob, candidate_finals(prob, plan, 15)), score_finals(prob, out)
    assert bool(b.feasible.all())
    assert bool((b.rank_key().double() >= a.rank_key().double()).all())
    assert float(b.fitness.mean()) > 1.5 * float(a.fitness.mean())
    perm = torch.tensor([2, 0, 3, 1])
    swapped = dataclasses.replace(prob, starts=prob.starts[:, perm])
    again = candidate_finals(swapped, meet(swapped, plan[:, perm], candidate_score(15)), 15)
    same = (again - out[:, perm]).abs().amax((1, 2)) <= 1e-4
    # two candidates whose F agree to float32's rounding (a meeting the repair spread, and the chain
    # at the same pass) rank either way in another numbering: then the plan differs, not its F
    tie = torch.isclose(score_finals(swapped, again).fitness, b.fitness, rtol=1e-5)
    assert bool((same | tie).all()) and int(same.sum()) >= len(same) - 2


def test_the_hybrids_polish_and_the_null_stage_run_where_asked():
    """HybridConfig(polish=...) moves the search's plan by gradient steps and never below it;
    a problem with optimise_nulls gets its nulls from the null stage, not the computed ones."""
    from uavswarm.problems.epoch import computed_nulls

    starts, jam = scenes(3)
    prob = EpochProblem(starts, jam, 1)
    cma = CMAESConfig(budget=100, population=10)
    plain = progressing(prob, HybridConfig(stages=(cma,)), generator=torch.Generator().manual_seed(0))
    hy = HybridConfig(stages=(cma,), polish=GradientConfig(starts=0, steps=5))
    pol = progressing(prob, hy, generator=torch.Generator().manual_seed(0))
    assert not torch.equal(plain.finals, pol.finals)
    assert bool((pol.score.fitness >= plain.score.fitness * (1 - 1e-5)).all())
    turned = EpochProblem(starts, jam, 1, optimise_nulls=True)
    sol = progressing(turned, cma, generator=torch.Generator().manual_seed(0))
    assert sol.nulls.shape == (3, 6, 4)
    assert not torch.allclose(sol.nulls, computed_nulls(turned, sol.trajectory))  # offsets from the null stage


def test_planner_configurations_round_trip():
    for cfg in (
        GAConfig(population=7),
        CMAESConfig(population=12),
        HybridConfig(),
        HybridConfig(stages=(CMAESConfig(),), polish=GradientConfig(starts=0, steps=5)),
        GradientConfig(starts=3),
        HybridConfig(stages=(CMAESConfig(),), repair=12),
        HybridConfig(budget_genes=8),
        HybridConfig(seeds=("grid", "pileup"), seed_polish=40),
        HybridConfig(runs=3),
    ):
        assert planner_from_dict(planner_to_dict(cfg)) == cfg
    # one run of every scene (the default) is left out, so the data sets planned before keep their names
    assert "runs" not in planner_to_dict(HybridConfig())
    with pytest.raises(TypeError, match="no optimiser for a GradientConfig"):
        optimize(
            lambda g: None, GeneSpace(torch.zeros(2), torch.ones(2)), GradientConfig(), 1, generator=torch.Generator()
        )
    with pytest.raises(ValueError, match="sigma0 must lie in"):
        CMAESConfig(sigma0=0)


@pytest.mark.parametrize("preset", ["standard", "released"])
def test_log_fitness_passes_gradcheck_in_float64(preset):
    cfg = RadioConfig.preset(preset)
    g = torch.Generator().manual_seed(3)
    pos = (torch.rand(3, 4, 2, generator=g, dtype=D64) * 60).requires_grad_()
    nul = (torch.rand(3, 4, generator=g, dtype=D64) * 360 - 180).requires_grad_()
    jam = torch.tensor([40.0, 500.0], dtype=D64)
    assert torch.autograd.gradcheck(
        lambda p, n: torch.log(link_metrics(p, n, jam, cfg).fitness), (pos, nul), eps=1e-6, atol=1e-6, rtol=1e-4
    )
    assert torch.autograd.gradcheck(
        lambda p: torch.log(link_metrics(p, "jammer", jam, cfg).fitness), (pos,), eps=1e-6, atol=1e-6, rtol=1e-4
    )
    # the out-of-place path computes the same values as the in-place no-grad path
    with torch.no_grad():
        plain = link_metrics(pos, nul, jam, cfg).fitness
    assert torch.allclose(link_metrics(pos, nul, jam, cfg).fitness.detach(), plain, rtol=1e-12)


def test_the_gradient_planners_penalty_is_the_summed_squared_shortfall_of_every_pair():
    """Rule 2: three finals on a line at 0, 15 and 50 m: only the (0, 15) pair is short, by
    20.02 - 15 m (the separation with its 0.1 % margin). Rule 3: two UAVs crossing, whose paths
    meet at the midpoint (closest approach 0 m, not at either end), and a third far away.
    Rule 1: none. The evaluations per scene: (starts + 1) x steps."""
    from uavswarm.planners.gradient import _shortfall, grad_evaluations

    sep = 20.0 * 1.001
    fin = torch.tensor([[[[0.0, 0.0], [15.0, 0.0], [50.0, 0.0]]]], dtype=D64)  # [S=1, K=1, N=3, 2]
    starts = torch.tensor([[[[0.0, 0.0], [0.0, 30.0], [50.0, 30.0]]]], dtype=D64)
    p2 = EpochProblem(starts[0, 0].unsqueeze(0).float(), torch.tensor([[60.0, 500.0]]), 2)
    assert float(_shortfall(p2, starts, fin)) == pytest.approx((sep - 15.0) ** 2, rel=1e-9)
    cross_s = torch.tensor([[[[0.0, 0.0], [40.0, 0.0], [200.0, 0.0]]]], dtype=D64)
    cross_f = torch.tensor([[[[40.0, 40.0], [0.0, 40.0], [200.0, 40.0]]]], dtype=D64)
    p3 = EpochProblem(cross_s[0, 0].unsqueeze(0).float(), torch.tensor([[60.0, 500.0]]), 3)
    got = float(_shortfall(p3, cross_s, cross_f))
    assert got == pytest.approx(sep**2, rel=1e-6)  # the crossing pair meets mid-path; the far one is clear
    # two UAVs closing on each other but stopping 40 m apart: the closest approach is the end, not
    # the point their lines would meet beyond it
    close_s = torch.tensor([[[[0.0, 0.0], [100.0, 0.0]]]], dtype=D64)
    close_f = torch.tensor([[[[30.0, 0.0], [70.0, 0.0]]]], dtype=D64)
    p3b = EpochProblem(close_s[0, 0].unsqueeze(0).float(), torch.tensor([[60.0, 500.0]]), 3)
    assert float(_shortfall(p3b, close_s, close_f)) == 0.0
    p1 = EpochProblem(starts[0, 0].unsqueeze(0).float(), torch.tensor([[60.0, 500.0]]), 1)
    assert float(_shortfall(p1, starts, fin)) == 0.0
    assert grad_evaluations(GradientConfig(starts=3, steps=50)) == 200
    starts4, jam = scenes(2)
    sol = gradient_plan(EpochProblem(starts4, jam, 2), GradientConfig(starts=1, steps=3), generator=torch.Generator())
    assert 0.0 < sol.seconds < 60.0  # its wall time


@pytest.mark.parametrize("rule", [2, 3])
def test_gradient_planning_is_feasible_and_never_below_its_seed(rule):
    starts, jam = scenes(20)
    prob = EpochProblem(starts, jam, rule)
    kept = keep_formation(starts, prob.target_cell, 60.0)
    sol = gradient_plan(prob, GradientConfig(starts=4, steps=60), generator=torch.Generator().manual_seed(0))
    assert bool(sol.score.feasible.all()) and bool(prob.target_cell.contains(sol.finals, atol=1e-5).all())
    assert not bool(check_collisions(interpolate(starts, sol.finals), rule, continuous=True).violated.any())
    base = score_finals(prob, kept).fitness
    assert bool((sol.score.fitness >= base * (1 - 1e-5)).all())
    assert float(sol.score.fitness.double().mean()) > 2 * float(base.double().mean())
    # as a polish of the GA: never below the GA's plan
    ga = progressing(prob, GAConfig(generations=10), generator=torch.Generator().manual_seed(0))
    pol = gradient_plan(
        prob, GradientConfig(starts=0, steps=30), generator=torch.Generator().manual_seed(0), seed=ga.finals
    )
    assert bool((pol.score.fitness >= ga.score.fitness * (1 - 1e-5)).all())
    assert math.isfinite(float(pol.score.fitness.double().mean()))


def test_cmaes_and_the_hybrid_solve_the_other_scenarios():
    """CMA-ES is a solver for every scenario the GA solves: static antenna (nulls only), static
    formation, a multi-epoch mission; never below the baseline it starts from."""
    from uavswarm.physics.radio import nulls_toward
    from uavswarm.planners.scenarios import mission, static_antenna, static_formation
    from uavswarm.problems.inputs import FORMATIONS

    g = torch.Generator().manual_seed(0)
    pos = torch.tensor(list(FORMATIONS.values()))
    jam = torch.tensor([[30.0, 500.0]]).expand(4, 2)
    sa = static_antenna(pos, jam, None, CMAESConfig(budget=600), generator=g)
    base = link_metrics(pos, nulls_toward(pos, jam), jam).fitness
    assert bool((sa.fitness >= base * (1 - 1e-5)).all()) and float((sa.fitness / base).mean()) > 1.5
    sf = static_formation(torch.tensor([[60.0, 500.0]]), None, None, HybridConfig(), generator=g, rule=2)
    assert bool(sf.feasible.all())
    starts, jm = scenes(3)
    m = mission(
        starts, jm, 330.0, 3, cfg=HybridConfig(stages=(GAConfig(generations=5), CMAESConfig(budget=200))), generator=g
    )
    assert bool(m.reached.all())
    flown = torch.arange(m.feasible.shape[1]).unsqueeze(0) < m.epochs.unsqueeze(1)  # epochs before arrival
    assert bool(m.feasible[flown].all())


def test_one_planner_table_names_plans_and_stores_every_kind():
    """Every planner configuration type has one entry: its name round-trips through the data sets'
    dicts, plan_epoch plans with it, and unknown types or names are refused by name."""
    from uavswarm.planners.exhaustive import ExhaustiveConfig
    from uavswarm.planners.gradient import GradientConfig
    from uavswarm.planners.optimize import PLANNER_KINDS, plan_epoch, planner_kind
    from uavswarm.problems.epoch import EpochProblem
    from uavswarm.workflows import registry

    configs = {
        "ga": GAConfig(population=6, generations=1),
        "cmaes": CMAESConfig(budget=24),
        "hybrid": HybridConfig(stages=(GAConfig(population=6, generations=1), CMAESConfig(budget=12))),
        "gradient": GradientConfig(starts=1, steps=2),
        "exhaustive": ExhaustiveConfig(),
    }
    assert [k.name for k in PLANNER_KINDS] == list(configs)
    starts = torch.tensor([[[5.0, 5.0], [5.0, 55.0], [55.0, 5.0], [55.0, 55.0]]] * 2)
    prob = EpochProblem(starts, torch.tensor([[60.0, 500.0], [10.0, 500.0]]), rule=2)
    for name, cfg in configs.items():
        assert planner_kind(cfg).name == name
        assert planner_from_dict(planner_to_dict(cfg)) == cfg and planner_to_dict(cfg)["kind"] == name
        sol = plan_epoch(prob, cfg, generator=torch.Generator().manual_seed(0))
        assert sol.finals.shape == (2, 4, 2) and bool(sol.score.feasible.all()), name
    with pytest.raises(ValueError, match="cannot teach the discrete set"):
        plan_epoch(prob, configs["gradient"], generator=torch.Generator(), discrete=True)
    with pytest.raises(TypeError, match="no planner for a dict"):
        planner_kind({})
    with pytest.raises(ValueError, match="unknown planner kind 'annealing'"):
        planner_from_dict({"kind": "annealing"})
    # the teachers of the registry plan with configurations of the table
    for name in registry.TEACHERS:
        for rule in (1, 2, 3):
            planner_kind(registry.algorithm(name).params().planner_config(rule))


def test_a_3d_plan_on_the_grid_is_refused():
    from uavswarm.physics.geometry import GeometryConfig
    from uavswarm.planners.ga import GAConfig
    from uavswarm.planners.scenarios import progressing
    from uavswarm.problems.epoch import EpochProblem

    geo = GeometryConfig(altitude_m=(30.0, 60.0))
    starts = torch.tensor([[[0.0, 0.0, 30.0], [30.0, 0.0, 40.0], [0.0, 30.0, 50.0], [30.0, 30.0, 60.0]]])
    prob = EpochProblem(starts, torch.tensor([[60.0, 500.0, 40.0]]), 2, geometry=geo)
    with pytest.raises(ValueError, match="discrete=True puts the finals on the target cell's grid, a plane"):
        progressing(prob, GAConfig(population=4, generations=1), generator=torch.Generator(), discrete=True)
    sol = progressing(prob, GAConfig(population=4, generations=1), generator=torch.Generator())
    assert sol.finals.shape == (1, 4, 3)


def test_the_gradient_plan_flies_the_problems_timeslots():
    from uavswarm.physics.geometry import GeometryConfig
    from uavswarm.problems.epoch import EpochProblem, score_finals

    geo = GeometryConfig(timeslots=4)
    starts = torch.tensor([[[0.0, 0.0], [30.0, 0.0], [0.0, 30.0], [30.0, 30.0]]])
    prob = EpochProblem(starts, torch.tensor([[60.0, 500.0]]), 2, geometry=geo)
    sol = gradient_plan(prob, GradientConfig(starts=1, steps=3), generator=torch.Generator().manual_seed(0))
    assert sol.trajectory.shape == (1, 4, 4, 2)
    assert torch.allclose(sol.trajectory, interpolate(prob.starts, sol.finals, 4))
    assert torch.allclose(sol.score.fitness, score_finals(prob, sol.finals).fitness, rtol=1e-5)


def test_the_gradient_objective_is_the_scorers_log_fitness_with_two_jammers():
    """J = log10 F_epoch - penalty * shortfall^2: with no penalty, the log of the one scorer's
    fitness, here with two jammers and every UAV's null at its strongest one."""
    from uavswarm.planners.gradient import plan_objective
    from uavswarm.problems.epoch import EpochProblem, score_finals

    starts = torch.tensor([[[0.0, 0.0], [30.0, 0.0], [0.0, 30.0], [30.0, 30.0]]] * 2, dtype=torch.float64)
    jams = torch.tensor([[[60.0, 500.0], [100.0, 300.0]], [[0.0, 400.0], [120.0, 200.0]]], dtype=torch.float64)
    prob = EpochProblem(starts, jams, 2)
    finals = torch.tensor([[[70.0, 10.0], [100.0, 10.0], [70.0, 45.0], [100.0, 45.0]]] * 2, dtype=torch.float64)
    want = torch.log10(score_finals(prob, finals).fitness)
    got = plan_objective(prob, finals.unsqueeze(1), 0.0)[:, 0]
    assert torch.allclose(got, want, rtol=1e-12)


def test_cmaes_restarts_only_once_its_step_has_shrunk_by_tol_sigma():
    """restarts="local" restarts a scene when sigma * max(D) falls below tol_sigma * sigma0: with
    tol_sigma = 0.05 the step must shrink 20-fold first, which on a 2-D sphere takes CMA-ES about
    20 generations (3 to 5 restarts in these 99 generations); a threshold of tol_sigma / sigma0
    (0.2, below the first step of 0.25) restarts every few generations."""
    from uavswarm.problems.epoch import Score

    space = GeneSpace(torch.zeros(2, dtype=torch.float64), torch.ones(2, dtype=torch.float64))

    def ev(g):
        f = -(g - 0.3).pow(2).sum(-1)
        return Score(f, f, f, torch.ones_like(f, dtype=torch.bool), torch.zeros_like(f))

    cfg = CMAESConfig(budget=600, population=6, sigma0=0.25, restarts="local", tol_sigma=0.05, stall_generations=1000)
    r = cmaes(ev, space, cfg, 8, generator=torch.Generator().manual_seed(0), dtype=torch.float64)
    assert 1 <= int(r.extras["restarts"].min()) and int(r.extras["restarts"].max()) <= 7


def test_runs_keep_each_scenes_best_of_independent_runs_and_check_their_values():
    """HybridConfig(runs=R): R copies of the scenes planned in one batch, each scene keeping its
    copy of the best rank (feasibility first), scored on the scenes themselves; at least as good,
    scene by scene, as any one of the copies, and better than one run on the mean."""
    starts, jam = scenes(8)
    prob = EpochProblem(starts, jam, 2)
    cfg = HybridConfig(stages=(CMAESConfig(budget=100, population=10, sigma0=0.3),), repair=15)
    gen = torch.Generator().manual_seed(3)
    many = progressing(prob, dataclasses.replace(cfg, runs=3), generator=gen)
    copies = progressing(prob.subset(torch.arange(8).repeat(3)), cfg, generator=torch.Generator().manual_seed(3))
    key = copies.score.rank_key().view(3, 8)
    # the best copy of each scene, scored again (in a batch of 8, not 24: the float rounding differs)
    assert torch.allclose(many.score.rank_key().double(), key.amax(0).double(), rtol=1e-5)
    best_copy = key.argmax(0) * 8 + torch.arange(8)
    assert torch.equal(many.finals, copies.finals[best_copy])
    one = progressing(prob, cfg, generator=torch.Generator().manual_seed(3))
    assert float(many.score.fitness.double().mean()) > float(one.score.fitness.double().mean())
    assert many.ga is None and many.seconds > 0
    for bad in (0, True, 2.0):
        with pytest.raises(ValueError, match="HybridConfig.runs must be an int >= 1"):
            HybridConfig(runs=bad)


def test_runs_keep_a_seed_plan_and_the_turned_nulls_of_the_run_kept():
    """A seed plan (``seed_finals``) stays the floor of every scene under runs, and a problem's
    optimised nulls are those of the run each scene keeps."""
    starts, jam = scenes(4)
    cfg = HybridConfig(stages=(CMAESConfig(budget=60, population=10),), runs=2)
    prob = EpochProblem(starts, jam, 1)
    seed = prob.target_cell.sample(4, 4, generator=torch.Generator().manual_seed(1), dtype=starts.dtype)
    sol = progressing(prob, cfg, generator=torch.Generator().manual_seed(0), seed_finals=seed)
    floor = score_finals(prob, seed).rank_key()
    assert bool((sol.score.rank_key() >= floor - 1e-5 * floor.abs()).all()), "below the seed plan"
    turned = EpochProblem(starts, jam, 1, optimise_nulls=True)
    sol = progressing(turned, cfg, generator=torch.Generator().manual_seed(0))
    one = dataclasses.replace(cfg, runs=1)
    copies = progressing(turned.subset(torch.arange(4).repeat(2)), one, generator=torch.Generator().manual_seed(0))
    kept = copies.score.rank_key().view(2, 4).argmax(0) * 4 + torch.arange(4)
    assert torch.equal(sol.finals, copies.finals[kept]) and torch.equal(sol.nulls, copies.nulls[kept])
    with pytest.raises(ValueError, match="seed_finals must have shape"):
        progressing(prob, cfg, generator=torch.Generator().manual_seed(0), seed_finals=seed[:2])


def test_runs_make_and_score_the_seeds_once_and_plan_as_if_each_copy_were_seeded_anew(monkeypatch):
    """Under runs the seeds are made once, for the scenes (not per copy), and the plans are bit for
    bit those of the copies planned with one run, each seeding itself (a seed draws no random
    numbers)."""
    from uavswarm.planners import scenarios

    starts, jam = scenes(3)
    prob = EpochProblem(starts, jam, 2)
    cfg = HybridConfig(
        stages=(CMAESConfig(budget=60, population=10),), repair=15, seeds=("grid", "pileup", "rendezvous"), runs=2
    )
    made = []
    real = scenarios.seed_plans

    def counted(problem, *a, **k):
        made.append(problem.n_scenarios)
        return real(problem, *a, **k)

    monkeypatch.setattr(scenarios, "seed_plans", counted)
    sol = progressing(prob, cfg, generator=torch.Generator().manual_seed(5))
    assert made == [3]
    one = dataclasses.replace(cfg, runs=1)
    copies = progressing(prob.subset(torch.arange(3).repeat(2)), one, generator=torch.Generator().manual_seed(5))
    assert made == [3, 6]
    kept = copies.score.rank_key().view(2, 3).argmax(0) * 3 + torch.arange(3)
    assert torch.equal(sol.finals, copies.finals[kept])
