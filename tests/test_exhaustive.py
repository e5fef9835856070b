"""The table-based exhaustive search against scoring every grid plan with the kernel."""

import itertools
import math

import pytest
import torch

from uavswarm import RadioConfig
from uavswarm.physics.geometry import GeometryConfig
from uavswarm.planners.exhaustive import MAX_PLANS, ExhaustiveConfig, exhaustive_discrete, plan_count
from uavswarm.problems.epoch import EpochProblem, score_finals
from uavswarm.problems.inputs import discrete_runs


def brute_force(prob: EpochProblem) -> torch.Tensor:
    """The best rank key of every scene, every grid plan scored by the kernel (score_finals)."""
    grid = prob.target_cell.grid(prob.geometry.grid_n)
    combos = torch.tensor(list(itertools.product(range(grid.shape[0]), repeat=prob.n_uavs)))
    keys = [
        score_finals(prob, grid[c].unsqueeze(0).expand(prob.n_scenarios, -1, -1, -1)).rank_key()
        for c in combos.split(4096)
    ]
    return torch.cat(keys, 1).amax(1)


def scenes(n_uavs, k, seed=0):
    g = torch.Generator().manual_seed(seed)
    starts = torch.rand(k, n_uavs, 2, generator=g) * 60
    jam = torch.stack([torch.rand(k, generator=g) * 1000 - 200, 500 * torch.rand(k, generator=g) + 30], -1)
    return starts, jam


@pytest.mark.parametrize("preset", ["standard", "released"])
@pytest.mark.parametrize("links", ["routed", "all"])
@pytest.mark.parametrize("rule", [1, 2, 3])
def test_exhaustive_equals_scoring_every_plan(preset, links, rule):
    # 3 UAVs (4,096 plans) on random starts and jammers anywhere, near and far
    starts, jam = scenes(3, 5, seed=rule)
    prob = EpochProblem(starts, jam, rule, RadioConfig.preset(preset), links=links)
    sol = exhaustive_discrete(prob, elements=4096)  # small batches: several plan and scene groups
    best = brute_force(prob)
    torch.testing.assert_close(sol.score.rank_key(), best, rtol=2e-6, atol=0.0)
    on_grid = (sol.finals.unsqueeze(-2) - prob.target_cell.grid(4)).abs().sum(-1).amin(-1)
    assert float(on_grid.max()) < 1e-4  # every final is a grid point


def test_exhaustive_equals_scoring_every_plan_for_the_paper_swarm():
    starts, jam = discrete_runs()
    pick = torch.tensor([0, 5000, 12739])
    for rule in (1, 3):
        prob = EpochProblem(starts[pick], jam[pick], rule)
        torch.testing.assert_close(exhaustive_discrete(prob).score.rank_key(), brute_force(prob), rtol=2e-6, atol=0.0)


@pytest.mark.parametrize("rule", [1, 3])
def test_relabelled_scenes_are_searched_once_and_get_the_relabelled_optimum(rule, monkeypatch):
    # 3 distinct scenes, each also with its UAVs numbered otherwise (as the test sets' orderings):
    # the search runs over the 3 distinct ones only, and every relabelling gets the same cells for
    # the same UAVs, its key that of the searched scene (and of scoring every plan)
    from uavswarm.planners import exhaustive as ex

    starts, jam = scenes(3, 3, seed=11)
    perms = [torch.tensor(p) for p in ([0, 1, 2], [2, 0, 1], [1, 2, 0], [0, 2, 1])]
    rel_starts = torch.cat([starts[:, p] for p in perms])  # [12, 3, 2]: scene i at rows i, 3 + i, ...
    rel_jam = jam.repeat(len(perms), 1)
    prob = EpochProblem(rel_starts, rel_jam, rule)
    first, order, rep_of = ex.relabellings(prob)
    assert first.tolist() == [0, 1, 2] and rep_of.tolist() == [0, 1, 2] * 4
    searched = []
    tables = ex._tables
    monkeypatch.setattr(ex, "_tables", lambda sub, *a: searched.append(sub.n_scenarios) or tables(sub, *a))
    sol = exhaustive_discrete(prob)
    assert sum(searched) == 3
    alone = exhaustive_discrete(EpochProblem(starts, jam, rule))
    for j, p in enumerate(perms):
        rows = slice(3 * j, 3 * j + 3)
        torch.testing.assert_close(sol.finals[rows], alone.finals[:, p])  # UAV i of the relabelling is UAV p[i]
        # the same key but for float32 sums in another order (up to 3.2e-6 relative on an AVX2 AMD CPU)
        torch.testing.assert_close(sol.score.rank_key()[rows], alone.score.rank_key(), rtol=1e-5, atol=0.0)
    torch.testing.assert_close(sol.score.rank_key(), brute_force(prob), rtol=2e-6, atol=0.0)


def test_exhaustive_keeps_the_speed_limit_when_some_cells_are_out_of_reach():
    # at 8 m/s a UAV reaches 89 m in the epoch's 5 x 2.23 s: from the start cell's west half the
    # target grid's east column (x = 120) is out of reach; the optimum never takes such a cell,
    # and equals scoring every plan (which counts the speed limit)
    geo = GeometryConfig.from_dict({"max_speed_mps": 8.0})
    starts, jam = scenes(3, 4, seed=5)
    for rule in (1, 3):
        prob = EpochProblem(starts, jam, rule, geometry=geo)
        far = torch.linalg.vector_norm(prob.target_cell.grid(4).view(1, 1, -1, 2) - starts.unsqueeze(2), dim=-1)
        assert bool((far > geo.max_displacement_m).any())  # some cells are out of some UAV's reach
        sol = exhaustive_discrete(prob, elements=4096)
        torch.testing.assert_close(sol.score.rank_key(), brute_force(prob), rtol=2e-6, atol=0.0)
        reach = torch.linalg.vector_norm(sol.finals - starts, dim=-1)
        assert bool((reach <= geo.max_displacement_m * (1 + 1e-6)).all())


def test_exhaustive_on_another_grid_and_cell():
    # a 3 x 3 grid on a shifted, non-square target cell: the centroid table follows the lattice
    geo = GeometryConfig.from_dict(
        {"grid_n": 3, "target_cell": {"x_min": 70.0, "x_max": 130.0, "y_min": -10.0, "y_max": 80.0}}
    )
    starts, jam = scenes(4, 3, seed=7)
    prob = EpochProblem(starts, jam, 2, geometry=geo)
    assert plan_count(prob) == 9**4
    torch.testing.assert_close(exhaustive_discrete(prob).score.rank_key(), brute_force(prob), rtol=2e-6, atol=0.0)


def test_exhaustive_refuses_what_does_not_scale():
    starts, jam = scenes(8, 1)
    prob = EpochProblem(starts, jam, 1)
    assert plan_count(prob) == 16**8 > MAX_PLANS
    with pytest.raises(ValueError, match="does not scale"):
        exhaustive_discrete(prob)
    shadowed = EpochProblem(*scenes(4, 1), 1, RadioConfig.preset("standard", shadowing_sigma_db=4.0))
    with pytest.raises(ValueError, match="shadowing_sigma_db"):
        exhaustive_discrete(shadowed)
    with pytest.raises(TypeError, match="ExhaustiveConfig"):
        exhaustive_discrete(EpochProblem(*scenes(4, 1), 1), "exhaustive")
    with pytest.raises(ValueError, match="elements"):
        exhaustive_discrete(EpochProblem(*scenes(4, 1), 1), elements=10)


def test_exhaustive_is_the_teacher_of_a_data_set(tmp_path):
    from uavswarm.learning import datasets as ds
    from uavswarm.planners.optimize import planner_to_dict

    spec = ds.DatasetSpec(
        kind="discrete",
        rule=2,
        runs=(0, 12740, 3185),
        chunk_runs=2,
        orderings=False,
        planner=planner_to_dict(ExhaustiveConfig()),
    )
    assert spec.teacher == "exhaustive"
    data = ds.load(ds.generate(spec, str(tmp_path / "d.npz"), progress=False))
    starts, jam = ds.run_inputs(spec)
    prob = spec.problem(starts, jam)
    torch.testing.assert_close(torch.as_tensor(data.fitness), brute_force(prob).double(), rtol=2e-6, atol=0.0)


def test_rule_3_optimum_keeps_the_continuous_closest_approach():
    """Against brute force over all 256 plans of two UAVs, with the rule-3 check in force: on some of
    these scenes the best plan under the timeslot-only check crosses paths between timeslots, so the
    continuous check changes the optimum, and the exhaustive search must follow it."""
    import itertools

    from uavswarm.physics.geometry import check_collisions, interpolate
    from uavswarm.problems.epoch import EpochProblem, score_finals

    g = torch.Generator().manual_seed(0)
    starts = torch.rand(40, 2, 2, generator=g) * 60
    starts = starts[(starts[:, 0] - starts[:, 1]).norm(dim=-1) >= 20]
    jam = torch.stack([torch.rand(len(starts), generator=g) * 120, torch.full((len(starts),), 500.0)], -1)
    best = {}
    for cont in (True, False):
        prob = EpochProblem(starts, jam, 3, continuous_rule3=cont)
        cand = prob.target_cell.grid(4)[torch.tensor(list(itertools.product(range(16), repeat=2)))]
        best[cont] = score_finals(prob, cand.unsqueeze(0).expand(len(starts), -1, -1, -1)).rank_key().amax(1)
    assert bool((best[True] != best[False]).any())  # the check matters on these scenes
    prob = EpochProblem(starts, jam, 3, continuous_rule3=True)
    sol = exhaustive_discrete(prob)
    got = score_finals(prob, sol.finals).rank_key()
    assert torch.allclose(got, best[True], rtol=1e-5)  # the exhaustive tables round in float32
    traj = interpolate(prob.starts, sol.finals, prob.geometry.timeslots)
    assert not bool(check_collisions(traj, 3, continuous=True).violated.any())


def _every_plan(prob: EpochProblem, ex):
    """The digits [K^N, N] of every plan, the search's tables and start F, and every plan's exact
    key [S, K^N] (what scoring every plan gives, before any pruning)."""
    from uavswarm.problems.epoch import start_metrics

    digits, keys = ex.every_plan_keys(prob)
    tables = ex._tables(prob, torch.float32, "cpu")
    return digits, tables, start_metrics(prob, torch.float32, "cpu")[0].view(-1), keys


BOUND_CASES = [
    ("standard", "routed", 1, {}),
    ("standard", "all", 2, {}),
    ("released", "routed", 3, {}),
    ("released", "all", 1, {}),
    ("standard", "routed", 3, {"alpha": 0.5, "beta": 2.0}),
    ("standard", "routed", 2, {"interference_at": "transmitter"}),
]


@pytest.mark.parametrize("preset,links,rule,radio", BOUND_CASES)
def test_the_bounds_hold_for_every_plan_and_every_prefix(preset, links, rule, radio):
    """The branch and bound prunes by upper bounds: each plan's bound is at least its exact key,
    and each prefix's (UAVs 0 .. N-2 placed) at least the best key of the plans that complete it,
    on scenes with out-of-reach cells (8 m/s) and jammers near and far."""
    from uavswarm.planners import exhaustive as ex

    geo = GeometryConfig.from_dict({"max_speed_mps": 8.0})
    prob = EpochProblem(*scenes(3, 6, seed=rule), rule, RadioConfig.preset(preset, **radio), geo, links=links)
    digits, tables, f0, keys = _every_plan(prob, ex)
    links_b = ex._link_bounds(prob, tables)
    every = torch.arange(prob.n_scenarios)
    plan_b = ex._bounds(prob, tables, links_b, f0, every, digits.expand(prob.n_scenarios, -1, -1), torch.float32)
    assert bool((plan_b + plan_b.abs() * 1e-6 >= keys).all())
    k = prob.geometry.grid_n**2
    prefix_b = ex._bounds(
        prob, tables, links_b, f0, every, digits[::k, :-1].expand(prob.n_scenarios, -1, -1), torch.float32
    )
    best_of_prefix = keys.view(prob.n_scenarios, -1, k).amax(-1)
    assert bool((prefix_b + prefix_b.abs() * 1e-6 >= best_of_prefix).all())
    if rule == 1:  # a bound that prunes: most prefixes fall below the optimum
        assert float((prefix_b >= keys.amax(1, keepdim=True)).float().mean()) < 0.5


@pytest.mark.parametrize("preset,links,rule,radio", BOUND_CASES + [("standard", "routed", 1, {"alpha": -1.0})])
def test_the_search_returns_the_first_best_plan_of_scoring_every_plan(preset, links, rule, radio):
    """Bit for bit the plan that scoring every plan in index order keeps (the first of the best
    keys), whatever the pruning and the order of the search; with alpha < 0 nothing is pruned."""
    from uavswarm.planners import exhaustive as ex

    geo = GeometryConfig.from_dict({"max_speed_mps": 8.0})
    prob = EpochProblem(*scenes(3, 6, seed=10 + rule), rule, RadioConfig.preset(preset, **radio), geo, links=links)
    digits, _, _, keys = _every_plan(prob, ex)
    want = prob.target_cell.grid(4)[digits[keys.max(dim=1).indices]]
    got = exhaustive_discrete(prob, elements=4096)
    assert torch.equal(got.finals, want)


def test_equal_keys_go_to_the_plan_of_the_smallest_index():
    # the search meets plans in the order of their bounds, not of their index: of equal keys it
    # keeps the smallest index, as scoring every plan in index order would (within a round and
    # across rounds, scene by scene)
    from uavswarm.planners import exhaustive as ex

    best_key, best = torch.full((3,), -math.inf), torch.full((3,), 99)
    scene = torch.tensor([0, 0, 0, 1, 1, 2])
    plan = torch.tensor([40, 7, 12, 5, 3, 8])
    key = torch.tensor([2.0, 2.0, 1.0, -1.5, -1.5, 4.0])
    best_key, best = ex._keep_best(best_key, best, scene, plan, key, 99)
    assert best.tolist() == [7, 3, 8] and best_key.tolist() == [2.0, -1.5, 4.0]
    # a later round: an equal key of a smaller index wins, of a larger one does not, a better key wins
    best_key, best = ex._keep_best(
        best_key, best, torch.tensor([0, 1, 2]), torch.tensor([2, 9, 9]), torch.tensor([2.0, -1.5, 5.0]), 99
    )
    assert best.tolist() == [2, 3, 9] and best_key.tolist() == [2.0, -1.5, 5.0]


def test_the_search_scores_few_plans_of_the_paper_scenes(monkeypatch):
    """The point of the bounds: on the paper's data-set scenes the search scores a few percent of
    the 65,536 plans exactly (counted, not timed), and finds the optimum of scoring every plan."""
    from uavswarm.planners import exhaustive as ex

    starts, jam = discrete_runs()
    pick = torch.tensor([3, 4000, 9000])
    scored = []
    keys = ex._plan_keys
    monkeypatch.setattr(ex, "_plan_keys", lambda *a: scored.append(a[4].shape[0] * a[4].shape[1]) or keys(*a))
    for rule in (1, 3):
        prob = EpochProblem(starts[pick], jam[pick], rule)
        scored.clear()
        sol = exhaustive_discrete(prob)
        assert sum(scored) < 0.05 * 65536 * len(pick)
        torch.testing.assert_close(sol.score.rank_key(), brute_force(prob), rtol=2e-6, atol=0.0)
