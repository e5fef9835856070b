import os

import numpy as np
import pytest
import torch

from uavswarm.learning import datasets as ds
from uavswarm.learning.sl import SLConfig, SwarmRegressor, evaluate_learner, sweep_knn
from uavswarm.physics.geometry import GeometryConfig, check_collisions, interpolate
from uavswarm.planners.scenarios import random_finals
from uavswarm.problems.metrics import bootstrap_ci, plan_metrics
from uavswarm.workflows.artifacts import shipped_dataset

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FAST = {
    "knn": SLConfig(learner="knn", k=2),
    "rf": SLConfig(learner="rf", rf_trees=20),
    "xgb": SLConfig(learner="xgb", xgb_trees=60, xgb_max_depth=6),
}


def small(rule):
    return ds.load(shipped_dataset("discrete", rule, small=True))


def continuous(rule):
    return ds.load(shipped_dataset("continuous", rule))


def test_knn_with_k1_returns_the_training_targets():
    d = small(2)
    m = SwarmRegressor(SLConfig(learner="knn", k=1)).fit(d)
    pred = m.predict(d.features[:500])
    assert np.array_equal(pred.reshape(500, 8), d.targets[:500])


@pytest.mark.parametrize("rule", [1, 2, 3])
def test_every_learner_beats_random_on_held_out_rows(rule):
    d = small(rule)
    train, held = d.subset(d.run_index % 5 != 0), d.subset(d.run_index % 5 == 0)
    prob, _ = held.to_problem()
    rnd = plan_metrics(prob, random_finals(prob, generator=torch.Generator().manual_seed(0)).finals)["summary"]
    for name, cfg in FAST.items():
        m = SwarmRegressor(cfg).fit(train)
        s = evaluate_learner(m, held, repair=rule > 1)["summary"]
        # violations score 0 (random finals collide ~86 % of the time under rules 2-3)
        assert s["fitness_feasible_mean"] > rnd["fitness_feasible_mean"], name
        if rule == 1:
            assert s["fitness_mean"] > rnd["fitness_mean"], name
        assert s["med_m"] < 40 and s["time_per_decision_s"] > 0


@pytest.mark.parametrize("rule", [2, 3])
def test_repair_gives_zero_collisions_inside_the_cell(rule):
    train, test = small(rule), continuous(rule)
    cell = GeometryConfig().target_cell
    for name in ("knn", "xgb"):
        m = SwarmRegressor(FAST[name]).fit(train)
        raw = evaluate_learner(m, test)
        fixed = evaluate_learner(m, test, repair=True)
        assert raw["summary"]["collision_pct"] > 0  # there was something to repair
        assert fixed["summary"]["collision_pct"] == 0.0
        assert bool(cell.contains(fixed["finals"], atol=1e-4).all())
        prob, _ = test.to_problem()
        traj = interpolate(prob.starts, fixed["finals"])
        assert not bool(check_collisions(traj, rule, continuous=True).violated.any())


def test_save_load_round_trip_and_feature_layout(tmp_path):
    d = small(1)
    for name, cfg in FAST.items():
        m = SwarmRegressor(cfg).fit(d)
        path = m.save(str(tmp_path / f"{name}.pkl"))
        back = SwarmRegressor.load(path, expect_features=d.feature_names, expect_rule=1)
        assert np.array_equal(back.predict(d.features[:300]), m.predict(d.features[:300]))
        assert back.meta["dataset"] == d.spec.fingerprint() and back.meta["rule"] == 1
        assert set(back.meta["versions"]) >= {"sklearn", "xgboost", "numpy"}
    swapped = list(d.feature_names)
    swapped[2], swapped[3] = swapped[3], swapped[2]
    with pytest.raises(ValueError, match="feature layout mismatch"):
        SwarmRegressor.load(path, expect_features=swapped)
    with pytest.raises(ValueError, match="fitted for rule 1, not rule 2"):
        SwarmRegressor.load(path, expect_rule=2)
    import dataclasses

    with pytest.raises(ValueError, match="feature layout mismatch"):
        evaluate_learner(back, dataclasses.replace(continuous(1), feature_names=swapped))


def test_a_saved_forest_keeps_what_prediction_reads_only(tmp_path):
    """The saved trees hold the splits and the leaves' values: the loaded forest predicts the same
    bit for bit (one thread: several sum the trees in any order) from a file far smaller than the
    whole forest's pickle at the same compression, and the model in memory keeps its statistics."""
    import lzma
    import pickle

    from uavswarm.learning.sl import MODEL_XZ_PRESET

    d = small(2)
    m = SwarmRegressor(SLConfig(learner="rf", rf_trees=8, n_jobs=1)).fit(d)
    path = m.save(str(tmp_path / "rf.pkl"))
    whole = lzma.compress(pickle.dumps({"meta": m.meta, "model": m.model}), preset=MODEL_XZ_PRESET)
    assert os.path.getsize(path) < 0.6 * len(whole)
    back = SwarmRegressor.load(path, expect_features=d.feature_names, expect_rule=2)
    back.model.n_jobs = m.model.n_jobs = 1
    x = np.concatenate([d.features[:500], d.features[:500] + np.float32(7.3)])  # rows between the training ones too
    assert np.array_equal(back.predict(x), m.predict(x))
    for kept, saved in zip(m.model.estimators_, back.model.estimators_):
        assert float(kept.tree_.impurity.sum()) > 0 and float(saved.tree_.impurity.sum()) == 0
        assert np.array_equal(kept.tree_.threshold, saved.tree_.threshold)
        leaves = kept.tree_.children_left == -1
        assert np.array_equal(kept.tree_.value[leaves], saved.tree_.value[leaves])


def test_learner_errors():
    with pytest.raises(ValueError, match="unknown learner 'svm'"):
        SLConfig(learner="svm")
    with pytest.raises(RuntimeError, match="not fitted"):
        SwarmRegressor(SLConfig()).predict(np.zeros((1, 10)))
    m = SwarmRegressor(SLConfig(learner="knn", k=3)).fit(small(1))
    with pytest.raises(ValueError, match=r"features must have shape \[M, 10\]"):
        m.predict(np.zeros((4, 9)))
    with pytest.raises(FileNotFoundError, match="model file not found"):
        SwarmRegressor.load("/nonexistent/model.pkl")


def test_knn_sweep_and_bootstrap():
    train, test = small(2), continuous(2)
    rows = sweep_knn(train, test, ks=[1, 3])
    assert [r["k"] for r in rows] == [1, 3]
    # k = 1 plans the finals of the nearest training row in standardised feature space: found
    # here by brute force in numpy, then scored
    x = train.features.astype(np.float64)
    mu, sd = x.mean(0), x.std(0)
    sd[sd == 0] = 1.0  # jammer_y is 500 in every row: a constant feature is left unscaled
    q = (test.features.astype(np.float64) - mu) / sd
    z = (x - mu) / sd
    nearest = np.argmin(((q[:, None, :] - z[None, :, :]) ** 2).sum(-1), axis=1)
    prob, _ = test.to_problem()
    finals = GeometryConfig().target_cell.clip(torch.as_tensor(train.targets[nearest]).view(-1, 4, 2))
    expected = plan_metrics(prob, finals)["summary"]
    assert rows[0]["fitness_mean"] == pytest.approx(expected["fitness_mean"], rel=1e-6)
    assert rows[0]["collision_pct"] == pytest.approx(expected["collision_pct"])
    assert rows[1]["fitness_mean"] != pytest.approx(rows[0]["fitness_mean"], rel=1e-3)  # k matters
    # the percentile bootstrap of the mean of 0..99: about mean +- 1.96 sd / sqrt(n) = 49.5 +- 5.66
    lo, hi = bootstrap_ci(np.arange(100.0))
    assert lo == pytest.approx(49.5 - 5.66, abs=0.8) and hi == pytest.approx(49.5 + 5.66, abs=0.8)
