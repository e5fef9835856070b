"""The supervised learners in worlds beyond the paper: a world's data set (drawn scenes taught
by a planner, UAVs in canonical order, resumable), KNN / RF / XGBoost fitted on it, their plans
equivariant to the UAVs' order, and their rows in the world's table."""

import os

import numpy as np
import pytest
import torch

from uavswarm.learning.sl import SLConfig, SwarmRegressor
from uavswarm.learning.world_datasets import WorldDataset, world_dataset
from uavswarm.physics.geometry import GeometryConfig
from uavswarm.physics.radio import RadioConfig
from uavswarm.planners.ga import GAConfig
from uavswarm.problems.epoch import EpochProblem
from uavswarm.problems.worlds import WorldConfig, canonical_order, world_features
from uavswarm.workflows.config import build_run_config

W = WorldConfig(
    label="w5",
    n_uavs=5,
    jammers=((0.0, 130.0, 400.0, 400.0), (0.0, 130.0, -300.0, -300.0)),
    motion={"model": "constant_velocity", "velocity_mps": [5.0, 0.0]},
    scenes=6,
    train_scenes=40,
)


def test_canonical_order_and_the_feature_layout():
    s = torch.tensor([[[30.0, 5.0], [10.0, 9.0], [10.0, 2.0], [50.0, 0.0]]])
    assert canonical_order(s).tolist() == [[2, 1, 0, 3]]
    prob = W.problems(2)
    x, order = world_features(prob)
    assert x.shape == (6, 2 * 2 + 2 * 2 + 5 * 2)
    assert torch.allclose(x[:, :4], prob.jammer.reshape(6, -1).to(x.dtype))
    assert torch.allclose(x[:, 4:8], torch.tensor([5.0, 0.0, 5.0, 0.0], dtype=x.dtype).expand(6, 4), atol=1e-6)
    ordered = x[:, 8:].view(6, 5, 2)
    assert bool((ordered[:, 1:, 0] >= ordered[:, :-1, 0]).all())  # sorted by x
    perm = torch.tensor([4, 2, 0, 1, 3])
    moved = EpochProblem(
        prob.starts[:, perm], prob.jammer, 2, prob.radio, prob.geometry, jammer_motion=prob.jammer_motion
    )
    assert torch.equal(world_features(moved)[0], x)  # one row for every ordering of a formation


def test_a_world_data_set_is_taught_by_the_planner_and_resumes(tmp_path):
    radio, base, geo = RadioConfig.preset("standard"), GeometryConfig(), W.geometry()
    path = str(tmp_path / "w5.npz")
    data = world_dataset(
        W,
        2,
        GAConfig(population=10, generations=3),
        rows=40,
        radio=radio,
        geometry=base,
        batch=16,
        path=path,
        teacher="ga",
        progress=False,
    )
    assert len(data) == 40 and data.features.shape == (40, 18) and data.targets.shape == (40, 10)
    assert data.meta["teacher"] == "ga" and data.meta["feature_names"][:2] == ["jammer1_x", "jammer1_y"]
    assert not os.path.exists(path + ".parts")  # merged, and the parts cleaned up
    again = WorldDataset.load(path)
    assert np.array_equal(again.features, data.features) and again.meta == data.meta
    # a rerun from the parts of an interrupted run gives the same rows
    parts = str(tmp_path / "part.npz")
    world_dataset(
        W,
        2,
        GAConfig(population=10, generations=3),
        rows=16,
        radio=radio,
        geometry=base,
        batch=16,
        path=parts,
        progress=False,
    )
    os.makedirs(parts + ".parts")
    os.replace(parts, os.path.join(parts + ".parts", "batch_00000.npz"))
    resumed = world_dataset(
        W,
        2,
        GAConfig(population=10, generations=3),
        rows=40,
        radio=radio,
        geometry=base,
        batch=16,
        path=parts,
        teacher="ga",
        progress=False,
    )
    assert np.allclose(resumed.targets, data.targets)
    # the teacher's finals are in the target cell, in canonical order of the features' starts
    fin = data.targets.reshape(40, 5, 2)
    cell = geo.target_cell
    assert fin[..., 0].min() >= cell.x_min - 1e-3 and fin[..., 0].max() <= cell.x_max + 1e-3


@pytest.mark.parametrize("learner", ["knn", "rf", "xgb"])
def test_learners_fit_a_world_and_plan_in_the_problems_uav_order(learner):
    radio = RadioConfig.preset("standard")
    data = world_dataset(
        W, 2, GAConfig(population=10, generations=3), rows=40, radio=radio, geometry=GeometryConfig(), progress=False
    )
    model = SwarmRegressor(SLConfig(learner=learner, k=1, rf_trees=10, xgb_trees=20, n_jobs=1)).fit_world(data)
    prob = W.problems(2)
    finals, per = model.plan_world(prob)
    assert finals.shape == (6, 5, 2) and per > 0 and bool(prob.target_cell.contains(finals, atol=1e-4).all())
    perm = torch.tensor([3, 0, 4, 2, 1])
    moved = EpochProblem(
        prob.starts[:, perm], prob.jammer, 2, prob.radio, prob.geometry, jammer_motion=prob.jammer_motion
    )
    assert torch.allclose(model.plan_world(moved)[0], finals[:, perm], atol=1e-5)  # UAV i keeps its own final
    repaired, _ = model.plan_world(prob, repair=True)
    from uavswarm.problems.epoch import score_finals

    assert bool(score_finals(prob, repaired).feasible.all())
    with pytest.raises(ValueError, match="fitted on the paper's data sets"):
        SwarmRegressor(SLConfig(), object(), {"target_names": ["a", "b"]}).plan_world(prob)


def test_train_py_algo_knn_in_a_world_and_its_rows(tmp_path):
    from uavswarm.workflows import evaluate, train

    cfg = {
        "algo": {"name": "knn", "k": 2},
        "teacher": "ga",
        "scenario": {
            "name": "world",
            "label": "w5",
            "n_uavs": 5,
            "scenes": 4,
            "train_scenes": 30,
            "jammers": [[0.0, 130.0, 400.0, 400.0]],
        },
        "rule": 3,
        "artifacts_dir": str(tmp_path / "art"),
        "out_dir": str(tmp_path / "out"),
        "eval": {"rules": [3], "algorithms": ["knn", "random"], "figures": False},
    }
    run = build_run_config(cfg)
    lines = []
    out = train(run, str(tmp_path / "run"), log=lines.append)
    assert os.path.basename(out["model"]).startswith("w5_knn_rule3-") and os.path.exists(out["model"])
    assert any("taught by ga" in x for x in lines)
    assert len(os.listdir(tmp_path / "art" / "worlds")) == 1
    res = evaluate(build_run_config({**cfg, "scenario": {**cfg["scenario"], "scenes": 6}}), log=lambda *_: None)
    names = [r["algorithm"] for r in res["rows"]]
    assert names == ["knn", "knn+repair", "random", "null_to_jammer"]
    assert res["rows"][1]["collision_pct"] == 0.0
    with pytest.raises(ValueError, match="teacher=exhaustive"):
        train(build_run_config({**cfg, "teacher": "exhaustive"}), str(tmp_path / "r2"), log=lambda *_: None)


def test_a_world_data_sets_name_follows_its_teacher_and_settings():
    from uavswarm.workflows.learners import world_dataset_path

    base = {"scenario": {"name": "world", "label": "w5", "n_uavs": 5}, "teacher": "ga"}
    paths = {
        world_dataset_path(build_run_config(c), 2)[0]
        for c in (
            base,
            {**base, "algo": {"name": "ga", "population": 20}},
            {**base, "teacher": "cmaes"},
            {**base, "scenario": {**base["scenario"], "n_uavs": 6}},
            {**base, "seed": 1},
        )
    }
    assert len(paths) == 5
    # what the test scenes are does not name the training set
    same = {**base, "scenario": {**base["scenario"], "scenes": 7, "jammer_obs": "bearing"}}
    assert world_dataset_path(build_run_config(same), 2)[0] == world_dataset_path(build_run_config(base), 2)[0]
