"""The best-known table: keys, merges, the gap columns, and the shipped plans re-scored."""

import math

import numpy as np
import pytest
import torch

from uavswarm import RadioConfig
from uavswarm.physics.geometry import GeometryConfig, check_collisions, interpolate
from uavswarm.problems.best_known import BestKnown, default_best_known_path, models_key, scene_keys
from uavswarm.problems.epoch import EpochProblem, score_finals
from uavswarm.problems.inputs import default_test_inputs_path, load_paper_test_inputs
from uavswarm.problems.metrics import plan_metrics
from uavswarm.workflows.config import world_dict


def world(preset: str) -> dict:
    return world_dict(RadioConfig.preset(preset), GeometryConfig(), "routed", True)


def test_relabelled_scenes_share_a_key_and_only_better_feasible_plans_are_kept(tmp_path):
    starts, jam = load_paper_test_inputs(default_test_inputs_path())
    starts, jam = starts[:3], jam[:3]
    perm = torch.tensor([2, 0, 3, 1])
    keys, _ = scene_keys(starts, jam)
    assert scene_keys(starts[:, perm], jam)[0] == keys and len(set(keys)) == 3
    prob = EpochProblem(starts, jam, 2)
    finals = starts + torch.tensor([60.0, 0.0])  # the formation plan
    sc = score_finals(prob, finals)
    t = BestKnown()
    m = models_key(world("standard"), 2)
    assert t.merge(m, 2, starts, jam, finals, sc.fitness.numpy(), sc.feasible.numpy(), "formation") == 3
    # the same plans, worse by half, or better but infeasible, change nothing
    assert t.merge(m, 2, starts, jam, finals, 0.5 * sc.fitness.numpy(), np.ones(3, bool), "worse") == 0
    assert t.merge(m, 2, starts, jam, finals, 2 * sc.fitness.numpy(), np.zeros(3, bool), "infeasible") == 0
    # a relabelled scene finds its entry; its stored finals are the plan renumbered
    f = t.fitness(m, starts[:, perm], jam)
    np.testing.assert_allclose(f, sc.fitness.double().numpy())
    assert np.isnan(t.fitness(models_key(world("released"), 2), starts, jam)).all()  # other models: none known
    assert np.isnan(t.fitness(models_key(world("standard"), 3), starts, jam)).all()  # another rule
    path = tmp_path / "bk.csv"
    t.save(str(path))
    again = BestKnown.load(str(path))
    np.testing.assert_allclose(again.fitness(m, starts, jam), f)
    assert again.entries.keys() == t.entries.keys()
    assert BestKnown.load(str(tmp_path / "missing.csv")).entries == {}
    path.write_text("models,rule\nabc,x\n")
    with pytest.raises(ValueError, match="line 2: not a best-known row"):
        BestKnown.load(str(path))


def test_the_gap_columns():
    starts, jam = load_paper_test_inputs(default_test_inputs_path())
    prob = EpochProblem(starts[:4], jam[:4], 2)
    finals = starts[:4] + torch.tensor([60.0, 0.0])
    f = score_finals(prob, finals).fitness.double().numpy()
    same = plan_metrics(prob, finals, best_known=f)["summary"]
    assert same["best_known_ratio"] == pytest.approx(1.0) and same["within_5pct_best"] == 100.0
    half = plan_metrics(prob, finals, best_known=np.array([2 * f[0], 2 * f[1], f[2], np.nan]))["summary"]
    assert half["best_known_ratio"] == pytest.approx((0.5 + 0.5 + 1.0) / 3)  # the unknown scene is left out
    assert half["within_5pct_best"] == pytest.approx(100 / 3)
    none = plan_metrics(prob, finals)["summary"]
    assert math.isnan(none["best_known_ratio"]) and math.isnan(none["within_5pct_best"])
    # a plan that breaks the rule is never within 5 %, whatever its F
    piled = starts[:4].mean(1, keepdim=True).expand(-1, 4, -1) + torch.tensor([60.0, 0.0])
    bad = plan_metrics(prob, piled, best_known=np.full(4, 1.0))["summary"]
    assert bad["collision_pct"] == 100.0 and bad["within_5pct_best"] == 0.0


@pytest.mark.parametrize("preset", ["standard", "released"])
def test_the_shipped_best_known_plans_are_feasible_and_score_what_the_table_says(preset):
    table = BestKnown.load(default_best_known_path())
    found = 0
    for rule in (1, 2, 3):
        m = models_key(world(preset), rule)
        for (models, key), e in table.entries.items():
            if models != m:
                continue
            starts = torch.as_tensor(e["starts"], dtype=torch.float32).view(1, -1, 2)
            jam = torch.as_tensor(e["jammer"], dtype=torch.float32).view(1, 2)
            assert scene_keys(starts, jam)[0] == [key]
            finals = torch.as_tensor(e["finals"], dtype=torch.float32).view(1, -1, 2)
            # alone, in the table's UAV order, in float32 (as the tables score) and float64: the plan
            # reaches at least the stored F (the lower of the two: a plan on a routed-link tie scores
            # by the last bit of its capacities), and is feasible
            for dt in (torch.float32, torch.float64):
                prob = EpochProblem(starts.to(dt), jam.to(dt), rule, RadioConfig.preset(preset))
                sc = score_finals(prob, finals.to(dt))
                assert bool(sc.feasible.all()), (preset, rule, key)
                assert float(sc.fitness) >= e["fitness"] * (1 - 1e-5), (preset, rule, key, dt)
            traj = interpolate(starts.double(), finals.double())
            assert not bool(check_collisions(traj, rule, continuous=True).violated.any()), (preset, rule, key)
            found += 1
    if found == 0:
        pytest.skip(f"no best-known plans for {preset} in {default_best_known_path()}")
    assert found >= 100


def test_the_script_merges_an_evaluations_plans_and_skips_rows_with_none_feasible(tmp_path):
    """``scripts/best_known.py --from <out_dir>``: a row whose every plan breaks the rule (all UAVs
    on one point under rule 3) is skipped by name, and the feasible row's plans still fill the
    table, one per scene (the formation moved into the target cell, rule 3's fallback)."""
    import importlib.util
    import os

    from uavswarm.physics.geometry.motion import keep_formation
    from uavswarm.workflows import artifacts
    from uavswarm.workflows.envs import compose

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    spec = importlib.util.spec_from_file_location("best_known_script", os.path.join(root, "scripts", "best_known.py"))
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    run = compose("eval.rules=[3]")
    prob, _ = artifacts.test_set(run, 3, lambda *a: None).to_problem(run.dtype)
    kept = keep_formation(prob.starts, prob.target_cell, run.geometry.corridor_shift_m)
    good = interpolate(prob.starts, kept, 6)
    pile = interpolate(prob.starts, kept.mean(-2, keepdim=True).expand_as(kept), 6)
    out = tmp_path / "eval"
    out.mkdir()
    np.savez(out / "samples.npz", kept_rule3_trajectories=good.numpy(), pile_rule3_trajectories=pile.numpy())
    table = tmp_path / "table.csv"
    assert script.main(["--from", str(out), "--table", str(table), "eval.rules=[3]"]) == 0
    t = BestKnown.load(str(table))
    assert len(t.entries) == 100  # the authors' 100 scenes, once each
    assert {e["planner"] for e in t.entries.values()} == {"kept"}
    fit = score_finals(prob, kept).fitness
    assert math.isclose(max(e["fitness"] for e in t.entries.values()), float(fit.max()), rel_tol=1e-4)
