"""Worlds beyond the paper: the world description, its test scenes, its Hydra presets and its
evaluation table, from Python and from the command line."""

import csv
import math
import os
import subprocess
import sys

import numpy as np
import pytest
import torch

from uavswarm.physics.geometry import Cell, GeometryConfig
from uavswarm.physics.jammers import Patrol, RandomWalk
from uavswarm.problems.worlds import WorldConfig
from uavswarm.workflows.config import ConfigError, build_run_config

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ENV = {**os.environ, "WANDB_MODE": "disabled", "PYTHONPATH": ROOT}


def test_the_cells_grow_with_the_swarm_at_the_papers_area_per_uav():
    base = GeometryConfig()
    assert base.for_swarm(4) is base and base.for_swarm(3) is base
    g8 = base.for_swarm(8)
    side = 60.0 * math.sqrt(2.0)
    assert g8.start_cell == Cell(0.0, side, 0.0, side)
    assert g8.target_cell == Cell(side, 2 * side, 0.0, side)
    assert g8.corridor_shift_m == pytest.approx(side)
    assert g8.jammer_x_range_m == pytest.approx((0.0, 2 * side))
    area = (g8.start_cell.x_max - g8.start_cell.x_min) * (g8.start_cell.y_max - g8.start_cell.y_min)
    assert area / 8 == pytest.approx(60.0 * 60.0 / 4)
    assert (g8.timeslots, g8.max_speed_mps, g8.grid_n, g8.jammer_y_m) == (6, 20.0, 4, 500.0)
    with pytest.raises(ValueError, match="n_uavs must be an int >= 2, got 1"):
        base.for_swarm(1)


def test_a_worlds_scenes_depend_on_the_seed_only():
    w = WorldConfig(n_uavs=8, jammers=((0.0, 170.0, 500.0, 500.0), (-50.0, 50.0, -300.0, -200.0)), scenes=20)
    p1, p2 = w.problems(1, seed=3), w.problems(2, seed=3)
    assert p1.starts.shape == (20, 8, 2) and p1.jammer.shape == (20, 2, 2)
    assert torch.equal(p1.starts, p2.starts) and torch.equal(p1.jammer, p2.jammer) and (p1.rule, p2.rule) == (1, 2)
    assert not torch.equal(w.problems(1, seed=4).starts, p1.starts)
    geo = w.geometry()
    assert bool(geo.start_cell.contains(p1.starts).all())
    d = torch.cdist(p1.starts, p1.starts) + torch.eye(8) * 1e9
    assert float(d.min()) >= 20.0 - 1e-4  # every pair at the minimum separation at the start
    assert bool((p1.jammer[:, 0, 1] == 500.0).all()) and bool((p1.jammer[:, 0, 0] <= 170.0).all())
    assert bool(Cell(-50.0, 50.0, -300.0, -200.0).contains(p1.jammer[:, 1]).all())
    assert p1.target_cell == geo.target_cell and not p1.paper_jammer


def test_a_random_walk_world_draws_its_paths_with_the_seed():
    w = WorldConfig(motion={"model": "random_walk", "sigma_mps": 5.0, "max_speed_mps": 8.0}, scenes=6)
    a, b = w.problems(2, seed=1), w.problems(2, seed=1)
    assert a.jammer_path.shape == (6, 6, 1, 2) and torch.equal(a.jammer_path, b.jammer_path)
    step = torch.linalg.vector_norm(a.jammer_path[:, 1:] - a.jammer_path[:, :-1], dim=-1)
    assert float(step.max()) <= 8.0 * 2.23 + 1e-4 and float(step.min()) > 0.0
    assert isinstance(w.jammer_motion(), RandomWalk)


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"label": "a b"}, "label: expected a folder name"),
        ({"n_uavs": 1}, "n_uavs: expected an int >= 2"),
        ({"scenes": 0}, "scenes: expected an int >= 1"),
        ({"jammers": ()}, "jammers: expected a non-empty list"),
        ({"jammers": ((0.0, 1.0, 2.0),)}, r"jammers\[0\]: expected \[x_min, x_max, y_min, y_max\]"),
        ({"jammers": ((5.0, 1.0, 2.0, 3.0),)}, r"jammers\[0\]: Cell needs x_min <= x_max"),
        ({"motion": {"model": "orbit"}}, "motion: model: unknown jammer motion 'orbit'"),
        ({"scale_cells": "yes"}, "scale_cells: expected true or false"),
        ({"nulls": "random"}, "nulls: expected 'strongest' or 'optimised'"),
        ({"nulls": "optimised", "altitude_m": (30.0, 90.0)}, "nulls: 'optimised' turns azimuth nulls in the plane"),
    ],
)
def test_bad_world_settings_are_refused_by_name(kw, match):
    with pytest.raises(ValueError, match=match):
        WorldConfig(**kw)


def test_a_bad_world_value_from_the_configuration_names_the_key():
    with pytest.raises(ConfigError, match=r"scenario\(world\)\.motion: unknown key\(s\) \['speed'\]"):
        build_run_config({"scenario": {"name": "world", "motion": {"model": "patrol", "speed": 3}}})
    with pytest.raises(ConfigError, match="algo=gradient runs under"):
        build_run_config({"algo": {"name": "gradient"}, "scenario": {"name": "world"}})


def test_evaluate_a_world_from_python(tmp_path):
    from uavswarm.workflows import evaluate

    run = build_run_config(
        {
            "scenario": {
                "name": "world",
                "label": "duo",
                "n_uavs": 6,
                "scenes": 4,
                "jammers": [[0.0, 150.0, 400.0, 400.0], [0.0, 150.0, -400.0, -400.0]],
                "motion": {"model": "constant_velocity", "velocity_mps": [-10.0, 0.0]},
            },
            "algo": {"name": "ga", "population": 12, "generations": 4},
            "out_dir": str(tmp_path),
            "eval": {"rules": [2], "algorithms": ["ga", "exhaustive", "knn", "random"]},
        }
    )
    lines = []
    out = evaluate(run, log=lines.append)
    assert out["skipped"] == ["exhaustive"] and any("skipping ['exhaustive']" in x for x in lines)
    assert any("python train.py algo=knn scenario=duo rule=2 trains it" in x for x in lines)  # no model: no row
    assert [r["algorithm"] for r in out["rows"]] == ["ga", "random", "null_to_jammer"]
    rows = {r["algorithm"]: r for r in out["rows"]}
    assert rows["ga"]["collision_pct"] == 0.0 and rows["null_to_jammer"]["collision_pct"] == 0.0
    assert rows["ga"]["fitness_mean"] >= rows["null_to_jammer"]["fitness_mean"]  # seeded with the formation plan
    assert rows["ga"]["med_m"] == 0.0
    folder = tmp_path / "worlds" / "duo"
    with open(folder / "comparison.csv") as f:
        assert [r["algorithm"] for r in csv.DictReader(f)] == ["ga", "random", "null_to_jammer"]
    s = np.load(folder / "samples.npz")
    jp = s["ga_rule2_jammer"]  # [S, T, J, 2]: the jammers fly west at 10 m/s, 22.3 m per timeslot
    assert jp.shape == (4, 6, 2, 2)
    assert np.allclose(np.diff(jp[..., 0], axis=1), -22.3, atol=1e-3) and np.allclose(np.diff(jp[..., 1], axis=1), 0.0)
    assert s["ga_rule2_trajectories"].shape == (4, 6, 6, 2)
    assert (folder / "trajectories_rule2.png").stat().st_size > 10_000


def test_evaluate_and_train_a_preset_from_the_command_line(tmp_path):
    cmd = [
        sys.executable,
        "evaluate.py",
        "scenario=swarm8_patrol",
        "scenario.scenes=3",
        "eval.rules=[1]",
        "eval.algorithms=[ga,random]",
        "algo.population=10",
        "algo.generations=3",
        f"out_dir={tmp_path}",
        f"hydra.run.dir={tmp_path}/hydra",
    ]
    r = subprocess.run(cmd, cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    folder = tmp_path / "worlds" / "swarm8_patrol"
    s = np.load(folder / "samples.npz")
    jp = s["random_rule1_jammer"]  # the patrol's closed form: out along +x at 20 m/s
    want = Patrol(((170.0, 0.0),), 20.0).path(torch.from_numpy(jp[:, 0]).double(), 6, 2.23).numpy()
    assert np.allclose(jp, want, atol=1e-3) and float(jp[0, -1, 0, 0] - jp[0, 0, 0, 0]) == pytest.approx(
        170 - 53.0, abs=0.1
    )
    assert s["ga_rule1_trajectories"].shape == (3, 6, 8, 2)
    cmd = [
        sys.executable,
        "train.py",
        "algo=cmaes",
        "scenario=swarm8_reactive",
        "rule=2",
        "scenario.scenes=2",
        "algo.budget=120",
        "algo.ga_generations=1",
        "algo.population=10",
        "~algo.by_rule.rule2",
        f"hydra.run.dir={tmp_path}/train",
    ]
    r = subprocess.run(cmd, cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    w = np.load(tmp_path / "train" / "world.npz")
    jp, traj = w["jammer_path"], w["trajectory"]
    assert jp.shape == (2, 6, 1, 2) and traj.shape == (2, 6, 8, 2)
    c = traj.mean(axis=2)  # the reactive jammer steps toward the centroid of the previous timeslot, 44.6 m
    step = jp[:, 1:, 0] - jp[:, :-1, 0]
    toward = c[:, :-1] - jp[:, :-1, 0]
    cos = (step * toward).sum(-1) / (np.linalg.norm(step, axis=-1) * np.linalg.norm(toward, axis=-1))
    assert np.allclose(cos, 1.0, atol=1e-5) and np.allclose(np.linalg.norm(step, axis=-1), 44.6, atol=1e-3)
    assert not bool(w["collision"].any())


TWO_JAMMERS = ((0.0, 170.0, 500.0, 500.0), (0.0, 170.0, -420.0, -420.0))


def test_optimised_nulls_turn_each_uav_s_null_and_never_lose_to_the_strongest_jammer():
    """A world with ``nulls: optimised``: zero offsets score as the strongest-jammer nulls; an
    offset turns the null by that angle at every timeslot (the nulls the scorer uses); every
    planner adds the null stage after the same finals, so each scene's plan is at least the
    strongest-jammer plan's, and against two jammers (a null can sit between them or favour
    the weakest link) it gains on average; the world table's planner rows carry their nulls."""
    from uavswarm.planners.ga import GAConfig
    from uavswarm.planners.scenarios import progressing
    from uavswarm.problems.epoch import computed_nulls, score_finals, score_trajectories
    from uavswarm.workflows.planners import make_plan_problem

    base = WorldConfig(n_uavs=6, jammers=TWO_JAMMERS, scenes=12)
    opt = WorldConfig(n_uavs=6, jammers=TWO_JAMMERS, scenes=12, nulls="optimised")
    assert "nulls" not in base.to_dict() and opt.to_dict()["nulls"] == "optimised"  # keys made before it stay
    p0, p1 = base.problems(2, dtype=torch.float64), opt.problems(2, dtype=torch.float64)
    assert torch.equal(p0.starts, p1.starts) and p1.optimise_nulls and not p0.optimise_nulls
    f = p0.target_cell.sample(12, 6, generator=torch.Generator().manual_seed(2), dtype=torch.float64)
    zero = score_finals(p1, f, null_offsets=torch.zeros(12, 6, dtype=torch.float64))
    assert torch.allclose(zero.fitness, score_finals(p0, f).fitness, rtol=1e-9)
    off = torch.linspace(-90.0, 90.0, 6, dtype=torch.float64).expand(12, 6)
    traj = torch.stack([p1.starts + (f - p1.starts) * k / 5 for k in range(6)], 1)
    turned = score_trajectories(p1, traj.unsqueeze(1), nulls=(computed_nulls(p1, traj) + off.unsqueeze(1)).unsqueeze(1))
    assert torch.allclose(score_finals(p1, f, null_offsets=off).fitness, turned.fitness.squeeze(1), rtol=1e-9)
    cfg = GAConfig(population=20, generations=15)
    a = progressing(p0, cfg, generator=torch.Generator().manual_seed(0))
    b = progressing(p1, cfg, generator=torch.Generator().manual_seed(0))
    assert torch.equal(a.finals, b.finals)  # the same finals stage, then the nulls
    assert bool((b.score.fitness >= a.score.fitness * (1 - 1e-9)).all()) and bool(b.score.feasible.all())
    assert float(b.score.fitness.mean()) > 1.5 * float(a.score.fitness.mean())
    assert not torch.allclose(b.nulls, a.nulls)
    run = build_run_config(
        {
            "scenario": {
                "name": "world",
                "n_uavs": 6,
                "jammers": [list(j) for j in TWO_JAMMERS],
                "scenes": 12,
                "nulls": "optimised",
            },
            "algo": {"name": "ga"},
        }
    )
    assert run.scenario_params.nulls == "optimised"
    plan = make_plan_problem("ga")(run, p1)
    assert plan.nulls is not None and plan.nulls.shape == (12, 6, 6)
    with pytest.raises(ValueError, match="optimise_nulls: the null stage turns the nulls of continuous finals"):
        progressing(p1, cfg, generator=torch.Generator().manual_seed(0), per_timeslot=True)


def test_optimised_nulls_are_refused_for_an_array():
    from uavswarm.physics.antenna import ArrayAntenna
    from uavswarm.physics.radio import RadioConfig

    with pytest.raises(ValueError, match="an ArrayAntenna computes its own weights"):
        WorldConfig(nulls="optimised", scenes=2).problems(1, RadioConfig.preset("standard", uav_antenna=ArrayAntenna()))
