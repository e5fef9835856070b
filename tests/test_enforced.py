"""Every accepted setting enforced, nothing finished lost: the speed limit on every epoch path,
starts outside the start cell, dead links, concurrent runs, rows kept as they finish, one run's
files per folder, seeds, sweeps that keep going, the Python API's edge cases."""

import csv
import json
import math
import os
import subprocess
import sys

import pytest
import torch
from conftest import ENV, run_cli, sweep_summaries

from uavswarm.physics.geometry import GeometryConfig, check_collisions, interpolate
from uavswarm.problems.epoch import EpochProblem, repair_plan, score_finals
from uavswarm.problems.inputs import load_paper_test_inputs
from uavswarm.workflows.config import MAX_SEED, ConfigError, EvalConfig, build_run_config

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
#: 6 m/s: 13.38 m per timeslot, 66.9 m per epoch: the mission can be flown (the start cell's far
#: corner is 60 m from the target cell), and the limit binds on most of the target cell
SLOW = GeometryConfig(max_speed_mps=6.0)
REACH = 6.0 * 2.23 * 5


def slow_problem(rule, k=6):
    starts, jam = load_paper_test_inputs(os.path.join(ROOT, "assets", "paper_test_inputs.csv"))
    return EpochProblem(starts[:k].double(), jam[:k].double(), rule, geometry=SLOW)


def assert_within_reach(problem, finals):
    d = torch.linalg.vector_norm(finals.double() - problem.starts.double(), dim=-1)
    assert d.max().item() <= REACH * (1 + 1e-6), d.max().item()
    assert bool(score_finals(problem, finals.to(problem.starts.dtype)).feasible.all()) or problem.rule > 1


# -- the speed limit -------------------------------------------------------------------------------


def test_a_mission_beyond_the_speed_limit_is_refused_at_start_up_with_the_numbers():
    with pytest.raises(
        ConfigError,
        match=r"needs 60 m to reach the target cell.*reach 55.75 m; max_speed_mps must "
        r"be at least 5.381",
    ):
        build_run_config({"geometry": {"max_speed_mps": 5}})
    with pytest.raises(ValueError, match="corridor_shift_m = 80"):
        GeometryConfig(corridor_shift_m=80.0, max_speed_mps=7.0)  # the cells can be flown (66.9 >= 60), the shift not
    assert GeometryConfig(max_speed_mps=6.0).max_displacement_m == pytest.approx(REACH)


def test_the_scorer_counts_a_plan_beyond_the_speed_limit_as_a_violation_under_every_rule():
    starts = torch.tensor([[[0.0, 0.0], [0.0, 40.0]]], dtype=torch.float64)
    jam = torch.tensor([[60.0, 500.0]], dtype=torch.float64)
    near = torch.tensor([[[60.0, 0.0], [60.0, 40.0]]], dtype=torch.float64)  # 60 m: within 66.9 m
    far = torch.tensor([[[120.0, 0.0], [60.0, 40.0]]], dtype=torch.float64)  # UAV 0 flies 120 m
    for rule in (1, 2, 3):
        p = EpochProblem(starts, jam, rule, geometry=SLOW)
        ok, bad = score_finals(p, near), score_finals(p, far)
        assert bool(ok.feasible.all()) and ok.violation.item() == 0.0
        assert not bool(bad.feasible.any())
        # the excess: 5 steps of 24 m against 13.38 m each, 120 - 66.9 = 53.1 m in all
        assert bad.violation.item() == pytest.approx(120.0 - REACH, rel=1e-9)
        from uavswarm.problems.metrics import plan_metrics

        assert plan_metrics(p, far.squeeze(0).unsqueeze(0))["summary"]["collision_pct"] == 100.0
    # the default limit (223 m) never binds in the paper's cells: the same plan is feasible there
    assert bool(score_finals(EpochProblem(starts, jam, 1), far).feasible.all())


def test_the_reach_keeps_finals_in_the_cell_where_it_meets_the_speed_limit_in_a_thin_lens():
    """A start 0.5 m into the start cell reaches the target cell (x >= 60) by 6.4 m at 6 m/s (66.9 m
    an epoch): the set of finals both in the cell and within reach is a thin lens, where alternating
    projections stop short of the cell (0.4 m, before the fix). Every final asked for (the cell's
    corners and beyond) comes back in the cell within CELL_TOL_M and within reach."""
    from uavswarm.physics.geometry import CELL_TOL_M, within_reach

    start = torch.tensor([[0.53, 6.37]], dtype=torch.float64)
    lo, hi = torch.tensor([60.0, 0.0], dtype=torch.float64), torch.tensor([120.0, 60.0], dtype=torch.float64)
    asked = torch.tensor([[120.0, 60.0], [120.0, 0.0], [60.0, 60.0], [200.0, -50.0], [61.0, 40.0]], dtype=torch.float64)
    for f in asked:
        got = within_reach(start, f.view(1, 2), REACH, lo, hi)[0]
        assert bool(((got >= lo - CELL_TOL_M) & (got <= hi + CELL_TOL_M)).all()), (f.tolist(), got.tolist())
        assert torch.linalg.vector_norm(got - start[0]).item() <= REACH * (1 + 1e-9)
    # a final within reach already is returned bit for bit
    near = torch.tensor([[60.5, 10.0]], dtype=torch.float64)
    assert torch.equal(within_reach(start, near, REACH, lo, hi), near)


def test_finals_outside_the_target_cell_break_the_epoch_as_a_flown_epoch_that_misses_it():
    """The target cell is [60, 120] x [0, 60]: UAV 1 ending 5 m short of it (x = 55), or 3 m past
    its top (y = 63), is infeasible under every rule, the metres outside added to the violation,
    and score_flown says the same of the plan flown straight; on the edge (x = 60) it is arrived."""
    from uavswarm.problems.epoch import score_flown

    starts = torch.tensor([[[10.0, 10.0], [10.0, 50.0]]], dtype=torch.float64)
    jam = torch.tensor([[60.0, 500.0]], dtype=torch.float64)
    for rule in (1, 2, 3):
        p = EpochProblem(starts, jam, rule)
        for last, outside in (((60.0, 50.0), 0.0), ((55.0, 50.0), 5.0), ((90.0, 63.0), 3.0)):
            finals = torch.tensor([[[100.0, 10.0], list(last)]], dtype=torch.float64)
            sc = score_finals(p, finals)
            flown = score_flown(p, interpolate(starts, finals, 6))
            assert bool(sc.feasible.item()) == (outside == 0.0) == bool(flown.feasible.item())
            assert sc.violation.item() == pytest.approx(outside, abs=1e-9)
            assert sc.fitness.item() == pytest.approx(flown.fitness.item(), rel=1e-9)


@pytest.mark.parametrize("rule", [1, 2, 3])
def test_every_planner_and_the_repair_keep_the_speed_limit(rule):
    from uavswarm.planners.cmaes import CMAESConfig
    from uavswarm.planners.exhaustive import ExhaustiveConfig, exhaustive_discrete
    from uavswarm.planners.ga import GAConfig
    from uavswarm.planners.gradient import GradientConfig, gradient_plan
    from uavswarm.planners.scenarios import progressing

    p = slow_problem(rule)
    g = torch.Generator().manual_seed(0)
    ga = progressing(p, GAConfig(population=12, generations=6), generator=g, dtype=torch.float64)
    cm = progressing(p, CMAESConfig(budget=150), generator=g, dtype=torch.float64)
    gr = gradient_plan(p, GradientConfig(starts=2, steps=8), generator=g, dtype=torch.float64)
    ex = exhaustive_discrete(p, ExhaustiveConfig(), dtype=torch.float64)
    for sol in (ga, cm, gr, ex):
        assert_within_reach(p, sol.finals)
        assert bool(sol.score.feasible.all()), sol.algorithm  # feasible plans exist (the formation plan)
    # the repair of plans far out of reach (the cell's far corner for every UAV)
    corner = torch.tensor([120.0, 60.0], dtype=torch.float64).expand(p.n_scenarios, p.n_uavs, 2).clone()
    assert_within_reach(p, repair_plan(p, corner))
    # a grid plan out of reach loses to any reachable one in the exhaustive search: under the
    # default limit the same scenes' optimum lies out of reach for some UAV
    fast = exhaustive_discrete(EpochProblem(p.starts, p.jammer, rule), ExhaustiveConfig(), dtype=torch.float64)
    assert torch.linalg.vector_norm(fast.finals - p.starts, dim=-1).max().item() > REACH


def test_learners_and_the_epoch_environment_keep_the_speed_limit():
    from uavswarm.learning import datasets as ds
    from uavswarm.learning.env import EnvConfig, SwarmEnvCore
    from uavswarm.learning.sl import SLConfig, SwarmRegressor
    from uavswarm.workflows.artifacts import shipped_dataset

    data = ds.load(shipped_dataset("discrete", 2, small=True))
    model = SwarmRegressor(SLConfig(learner="knn")).fit(data)
    p = slow_problem(2)
    for repair in (False, True):
        finals, _ = model.plan(p, repair=repair)
        assert_within_reach(p, finals)
    core = SwarmEnvCore(EnvConfig(num_envs=64, rule=1, geometry=SLOW, seed=3))
    core.reset()
    starts = core.starts.clone()
    drawn = torch.rand(64, core.num_actions, generator=torch.Generator().manual_seed(1)) * 2 - 1
    for a in (torch.ones(64, core.num_actions), drawn):
        core.reset()
        starts = core.starts.clone()
        reward, *_ = core.step(a)
        d = torch.linalg.vector_norm(core.pos - starts, dim=-1)
        assert d.max().item() <= REACH * (1 + 1e-5)
        assert bool((reward > 0).all())  # rule 1, every plan within reach: none scored 0


def test_the_default_limit_leaves_the_paper_plans_bit_for_bit():
    """Where the limit does not bind (the paper's cells: 134 m at most against 223 m), the reach
    returns the plans themselves, so every shipped artefact and table row stays as it was."""
    p = slow_problem(2)
    p = EpochProblem(p.starts, p.jammer, 2)
    f = torch.rand(6, 3, 4, 2, dtype=torch.float64, generator=torch.Generator().manual_seed(0)) * 60
    f = f + torch.tensor([60.0, 0.0], dtype=torch.float64)
    assert p.within_reach(f) is f


# -- test inputs -------------------------------------------------------------------------------------


def test_a_start_outside_the_start_cell_is_refused_naming_the_line(tmp_path):
    path = tmp_path / "inputs.csv"
    path.write_text(
        "jammer_x,jammer_y,start_x1,start_y1,start_x2,start_y2,start_x3,start_y3,start_x4,start_y4\n"
        "0,500,10,10,30,30,50,10,10,50\n"
        "0,500,10,10,30,30,500,10,10,50\n"
    )
    load_paper_test_inputs(str(path))  # without a geometry: read as it is
    with pytest.raises(ValueError, match=r"line 3: start 3 \(500, 10\) is outside the start cell \[0, 60\] x \[0, 60"):
        load_paper_test_inputs(str(path), geometry=GeometryConfig())
    out = run_cli(
        "evaluate.py",
        f"eval.test_inputs={path}",
        "eval.algorithms=[random]",
        "eval.rules=[2]",
        f"out_dir={tmp_path}/r",
        f"artifacts_dir={tmp_path}/a",
        f"hydra.run.dir={tmp_path}/run",
    )
    assert out.returncode != 0 and "line 3: start 3 (500, 10) is outside the start cell" in out.stderr


def test_a_csv_with_a_byte_order_mark_reads_as_without(tmp_path):
    src = os.path.join(ROOT, "assets", "paper_test_inputs.csv")
    bom = tmp_path / "bom.csv"
    bom.write_bytes(b"\xef\xbb\xbf" + open(src, "rb").read())
    a, b = load_paper_test_inputs(src), load_paper_test_inputs(str(bom))
    assert torch.equal(a[0], b[0]) and torch.equal(a[1], b[1])


# -- start-up checks ---------------------------------------------------------------------------------


def test_seeds_beyond_what_numpy_and_torch_take_are_refused_naming_seed():
    assert build_run_config({"seed": MAX_SEED}).seed == MAX_SEED
    for bad in (MAX_SEED + 1, 100000000000000000000, -1):
        with pytest.raises(ConfigError, match=r"seed: expected an int in \[0, 4294967295\]"):
            build_run_config({"seed": bad})


def test_a_repeated_algorithm_is_refused_as_a_repeated_rule_is():
    with pytest.raises(ValueError, match=r"algorithms: each algorithm once.*\['ga'\] repeated"):
        EvalConfig(algorithms=("ga", "random", "ga"))
    with pytest.raises(ConfigError, match="eval.algorithms: each algorithm once"):
        build_run_config({"eval": {"algorithms": ["ga", "ga"]}})


@pytest.mark.parametrize("key", ["out_dir", "artifacts_dir"])
def test_an_unwritable_folder_is_found_before_any_work(tmp_path, key):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    bad = f"{blocker}/sub"
    out = run_cli(
        "evaluate.py",
        "eval.algorithms=[knn]",
        "eval.rules=[2]",
        "dataset=small",
        "eval.max_inputs=1",
        f"out_dir={tmp_path / 'r' if key != 'out_dir' else bad}",
        f"artifacts_dir={tmp_path / 'a' if key != 'artifacts_dir' else bad}",
        f"hydra.run.dir={tmp_path}/run",
    )
    assert out.returncode == 2 and f"configuration error: {key}: cannot write into" in out.stderr, out.stderr[-2000:]
    assert not (tmp_path / "a" / "models").exists()  # nothing was fitted, nothing thrown away
    from uavswarm.workflows import evaluate

    with pytest.raises(ConfigError, match=f"{key}: cannot write into"):
        evaluate(build_run_config({key: bad, "eval": {"algorithms": ["random"]}}))


def test_the_python_api_names_its_arguments():
    for shape, what in (((0, 4, 2), "T = 0"), ((6, 1, 2), "N = 1")):
        with pytest.raises(ValueError, match=f"needs T >= 1 timeslots and N >= 2 UAVs.*{what}"):
            check_collisions(torch.zeros(shape), 2)
    if not torch.cuda.is_available():
        from uavswarm.learning.env import EnvConfig

        with pytest.raises(ValueError, match="EnvConfig.device: 'cuda' asked for, but torch sees no CUDA device"):
            EnvConfig(device="cuda")
    with pytest.raises(ValueError, match="EnvConfig.device: expected 'cpu' or 'cuda"):
        from uavswarm.learning.env import EnvConfig

        EnvConfig(device="gpu")


# -- evaluations that keep their work ------------------------------------------------------------------


def tiny(tmp_path, **eval_kw):
    return build_run_config(
        {
            "out_dir": str(tmp_path / "r"),
            "artifacts_dir": str(tmp_path / "a"),
            "eval": {
                "algorithms": ["ga", "null_to_jammer", "random"],
                "rules": [1, 2],
                "max_inputs": 1,
                "figures": False,
                **eval_kw,
            },
        }
    )


def read_rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_rows_are_kept_as_they_finish_and_a_rerun_continues(tmp_path, monkeypatch):
    from uavswarm.workflows import evaluate, registry

    whole = evaluate(tiny(tmp_path / "whole"), log=lambda m: None)["rows"]
    entry = registry.algorithm("random")
    real = entry.function("plan")
    calls = []

    def interrupted(ctx):
        calls.append(ctx.rule)
        if ctx.rule == 2:
            raise KeyboardInterrupt
        return real(ctx)

    monkeypatch.setattr(entry.load(), "plan", interrupted)
    with pytest.raises(KeyboardInterrupt):
        evaluate(tiny(tmp_path), log=lambda m: None)
    kept = read_rows(tmp_path / "r" / "comparison.csv")  # rule 1 whole, rule 2's GA and formation rows
    assert [(r["rule"], r["algorithm"]) for r in kept] == [
        ("1", "ga"),
        ("1", "null_to_jammer"),
        ("1", "random"),
        ("2", "ga"),
        ("2", "null_to_jammer"),
    ]
    monkeypatch.undo()
    seen = []
    rows = evaluate(tiny(tmp_path), log=seen.append)["rows"]
    assert sum("kept from the earlier run" in m for m in seen) == 5

    def strip(rs):  # NaN (e.g. no best-known plan) compares as its string
        return [{k: (str(v) if v != v else v) for k, v in r.items() if k != "time_per_decision_s"} for r in rs]

    assert strip(rows) == strip(whole)
    assert [float(r["fitness_mean"]) for r in read_rows(tmp_path / "r" / "comparison.csv")] == [
        r["fitness_mean"] for r in whole
    ]
    # where the time went: every unit's wall time, the kept ones' from the run that made them
    timing = read_rows(tmp_path / "r" / "timing.csv")
    units = [(r["rule"], r["algorithm"]) for r in timing[:-1]]
    assert units == [(str(r["rule"]), r["algorithm"]) for r in whole]
    assert [r["kept"] for r in timing[:-1]] == ["True"] * 5 + ["False"] * (len(units) - 5)
    assert all(float(r["wall_s"]) > 0 for r in timing[:-1])
    assert timing[-1]["algorithm"] == "total"
    assert float(timing[-1]["wall_s"]) == pytest.approx(
        sum(float(r["wall_s"]) for r in timing[:-1]), abs=0.01 * len(units)
    )
    assert sum(m.startswith("[time] ") for m in seen) == len(units) - 5
    # a finished run is made anew, and so is an interrupted one when told to start over
    seen.clear()
    evaluate(tiny(tmp_path), log=seen.append)
    assert not any("kept from the earlier run" in m for m in seen)
    monkeypatch.setattr(entry.load(), "plan", interrupted)
    with pytest.raises(KeyboardInterrupt):
        evaluate(tiny(tmp_path), log=lambda m: None)
    monkeypatch.undo()
    seen.clear()
    evaluate(tiny(tmp_path, resume=False), log=seen.append)
    assert not any("kept from the earlier run" in m for m in seen)


def test_a_folder_holds_one_run_and_its_log(tmp_path):
    from uavswarm.workflows import evaluate

    res = tmp_path / "r"
    res.mkdir()
    for stale in ("trajectories_rule3.png", "mission.png", "samples.npz", "comparison.md"):
        (res / stale).write_bytes(b"from an earlier run")
    (res / "notes.txt").write_text("the user's own file")
    (res / "planners.png").write_bytes(b"a benchmark's figure")  # not a file evaluate.py writes: kept
    evaluate(tiny(tmp_path), log=lambda m: None)
    assert sorted(p.name for p in res.iterdir() if not p.name.startswith(".")) == [
        "comparison.csv",
        "comparison.md",
        "evaluate.log",
        "notes.txt",
        "planners.png",
        "samples.npz",
        "timing.csv",
    ]
    assert (res / "samples.npz").read_bytes() != b"from an earlier run"
    log = (res / "evaluate.log").read_text()
    assert "[eval] rule 2 random" in log and "comparison.csv" in log
    assert json.load(open(res / ".run.json"))["complete"] is True


def test_a_radio_that_kills_every_link_is_reported(tmp_path):
    from uavswarm.workflows import evaluate

    run = build_run_config(
        {
            "out_dir": str(tmp_path / "r"),
            "artifacts_dir": str(tmp_path / "a"),
            "radio": {"preset": "standard", "pl_exponent": 100.0},
            "eval": {"algorithms": ["null_to_jammer", "random"], "rules": [2], "max_inputs": 1, "figures": False},
        }
    )
    seen = []
    rows = evaluate(run, log=seen.append)["rows"]
    assert all(r["fitness_mean"] == 0.0 for r in rows)
    assert any("WARNING: rule 2: every row's mean F is 0" in m and "pl_exponent 100.0" in m for m in seen)
    assert "WARNING" in (tmp_path / "r" / "evaluate.log").read_text()


def test_two_evaluations_at_once_share_what_one_builds(tmp_path):
    """Two ``evaluate.py`` into the same folders while the test set is not built yet: one builds
    it, the other waits for it (and says so), and both finish with the same table. The test holds
    the test set's lock until both processes wait on it, so they meet there whatever the load."""
    import time

    from uavswarm._io import build_lock
    from uavswarm.workflows.artifacts import dataset_name, dataset_spec, lock_dir

    run = build_run_config({"artifacts_dir": str(tmp_path / "a"), "eval": {"max_inputs": 2}})
    name = dataset_name(dataset_spec(run, 2, "continuous"))
    args = [
        "evaluate.py",
        "eval.max_inputs=2",
        "eval.algorithms=[ga,random]",
        "eval.rules=[2]",
        "eval.figures=false",
        f"artifacts_dir={tmp_path}/a",
    ]
    logs = [tmp_path / f"out{i}.txt" for i in range(2)]
    with build_lock(lock_dir(run), name, "the test set", lambda m: None):
        env = {**ENV, "PYTHONUNBUFFERED": "1"}
        procs = [
            subprocess.Popen(
                [sys.executable, *args, f"out_dir={tmp_path}/r{i}", f"hydra.run.dir={tmp_path}/{i}"],
                cwd=ROOT,
                env=env,
                stdout=open(log, "w"),
                stderr=subprocess.STDOUT,
                text=True,
            )
            for i, log in enumerate(logs)
        ]
        deadline = time.monotonic() + 300
        while not all("another process is building" in log.read_text() for log in logs):
            assert time.monotonic() < deadline and all(p.poll() is None for p in procs), [
                log.read_text()[-1500:] for log in logs
            ]
            time.sleep(0.2)
    for p in procs:
        p.wait(timeout=600)
    outs = [log.read_text() for log in logs]
    assert [p.returncode for p in procs] == [0, 0], [o[-2000:] for o in outs]
    assert sum("is not there yet: generating" in o for o in outs) == 1, [o[-1500:] for o in outs]  # built once
    a, b = (read_rows(tmp_path / f"r{i}" / "comparison.csv") for i in range(2))
    assert [r["fitness_mean"] for r in a] == [r["fitness_mean"] for r in b]


def test_a_lock_waits_for_its_holder(tmp_path):
    from multiprocessing import get_context

    from uavswarm._io import build_lock

    ctx = get_context("fork")
    started = ctx.Event()
    done = tmp_path / "made.txt"

    def holder():
        import time

        with build_lock(str(tmp_path), "x", "the thing", lambda m: None):
            started.set()
            time.sleep(0.5)
            done.write_text("made")

    p = ctx.Process(target=holder)
    p.start()
    assert started.wait(30)
    seen = []
    with build_lock(str(tmp_path), "x", "the thing", seen.append):
        assert done.read_text() == "made"  # the other process finished before this one went on
    p.join(30)
    assert seen and "another process is building the thing" in seen[0]


# -- sweeps --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("launcher", ["basic", "local_parallel"])
def test_one_bad_job_costs_a_sweep_nothing_else(tmp_path, launcher):
    args = [
        "train.py",
        "-m",
        "algo=null_to_jammer",
        "rule=4,2",
        "dataset=small",
        f"artifacts_dir={tmp_path}/a",
        f"hydra.sweep.dir={tmp_path}/sweep",
    ]
    if launcher != "basic":
        args.insert(2, f"hydra/launcher={launcher}")
    out = run_cli(*args)
    assert out.returncode != 0  # the failure is reported when the sweep ends
    summaries = sweep_summaries(tmp_path / "sweep")
    assert [(s["algo"], s["rule"]) for s in summaries] == [("null_to_jammer", 2)]
    failures = (tmp_path / "sweep" / "failures.txt").read_text()
    assert "rule=4" in failures and "collision rule must be 1, 2 or 3, got 4" in failures
    assert "rule: collision rule must be 1, 2 or 3, got 4" in out.stderr


def test_math_of_the_reach():
    assert math.isclose(SLOW.max_step_m * 5, REACH)
    traj = interpolate(torch.zeros(1, 2), torch.tensor([[REACH, 0.0]]))
    from uavswarm.physics.geometry import speed_violations

    assert not bool(speed_violations(traj, SLOW.max_step_m))  # exactly at the limit is allowed


def test_a_world_s_ppo_keeps_the_given_safety_rules_and_refuses_a_fixed_phase():
    """In a world PPO's settings hold as given: algo.safety_rules=[1, 2, 3] puts rule 1 inside the
    layer too (it was replaced by rules 2-3, silently), and algo.iterations_fixed, a phase on one
    fixed scene that a world does not have, is refused by name before any work (it was set to 0)."""
    from uavswarm.workflows.algorithms import ppo
    from uavswarm.workflows.envs import compose

    run = compose("scenario=swarm8_patrol", "algo=ppo", "algo.mode=timeslot", "algo.safety_rules=[1,2,3]", "rule=1")
    assert ppo.effective_params(run, run.params).safety_rules == (1, 2, 3)
    assert ppo.env_config(run, 1, ppo.effective_params(run, run.params)).safety_layer
    default = compose("scenario=swarm8_patrol", "algo=ppo", "algo.mode=timeslot", "rule=1")
    assert not ppo.env_config(default, 1, ppo.effective_params(default, default.params)).safety_layer
    for algo in ("ppo", "mappo"):
        with pytest.raises(ConfigError, match=r"iterations_fixed=50.*pass"):
            compose("scenario=swarm8_patrol", f"algo={algo}", "algo.iterations_fixed=50")
