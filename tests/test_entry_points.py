"""Hydra composition, the command line and a tiny end-to-end evaluation."""

import csv
import json
import os

import numpy as np
import pytest
import torch
from conftest import run_cli, sweep_summaries
from hydra import compose, initialize_config_dir

from uavswarm.workflows import registry
from uavswarm.workflows.config import ALGORITHMS, SCENARIOS, ConfigError, build_run_config
from uavswarm.workflows.outputs import COLUMNS

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CONF = os.path.join(ROOT, "conf")


def composed(*overrides):
    """The configuration Hydra composes for ``overrides``, as a plain dict (as the entry points do:
    the options come from the code). Other test modules import it."""
    from omegaconf import OmegaConf

    from uavswarm.workflows.config import register_configs

    register_configs()
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose(config_name="config", overrides=list(overrides))
    return OmegaConf.to_container(cfg, resolve=True)


def test_every_algo_and_scenario_composes_with_every_rule():
    combos = [(algo, scenario) for algo in ALGORITHMS for scenario in SCENARIOS]
    for k, (algo, scenario) in enumerate(combos):
        rule = 1 + k % 3  # the rules in turn (6 scenarios: each algorithm meets every rule)
        overrides = (f"algo={algo}", f"scenario={scenario}", f"rule={rule}")
        if scenario in registry.algorithm(algo).scenarios:
            run = build_run_config(composed(*overrides))
            assert (run.algo, run.scenario, run.rule) == (algo, scenario, rule)
            assert isinstance(run.params, registry.algorithm(algo).params)
            assert isinstance(run.scenario_params, registry.scenario(scenario).params)
        else:  # only the GA runs the other scenarios: refused, not ignored
            with pytest.raises(ConfigError, match=f"algo={algo} runs under"):
                build_run_config(composed(*overrides))
    run = build_run_config(composed("algo=ppo", "radio=released", "antenna=omni"))
    assert run.radio.name == "released" and run.radio.interference_at == "transmitter"
    assert run.radio.uav_antenna.gain_db.__self__.__class__.__name__ == "OmniPattern"
    assert run.params.num_envs == 4096 and run.params.bc_rows == 300_000
    assert build_run_config(composed("algo=knn", "algo.k=7")).params.k == 7
    assert build_run_config(composed("radio.pl_exponent=3.5")).radio.pl_exponent == 3.5
    assert build_run_config(composed("algo=random", "algo.nulls=random")).params.nulls == "random"


@pytest.mark.parametrize(
    "overrides, match",
    [
        (["rule=4"], "rule: collision rule must be 1, 2 or 3, got 4"),
        (["rule=two"], "rule: collision rule must be 1, 2 or 3, got 'two'"),
        (["algo=knn", "algo.k=0"], "algo\\(knn\\): SLConfig.k must be an int >= 1, got 0"),
        (["algo=ga", "algo.crossover=one_point"], "unknown crossover 'one_point'"),
        (["dtype=float16"], "dtype: expected one of"),
        (["radio.preset=paper"], "unknown radio preset 'paper'"),
        (["eval.rules=[1,5]"], "eval.rules: collision rule must be 1, 2 or 3, got 5"),
        (["algo=ppo", "algo.safety_rules=[2,4]"], "algo\\(ppo\\).safety_rules: expected a list of collision rules"),
        (["compile=sometimes"], "compile: expected true or false, got 'sometimes'"),
        (["algo=ppo", "algo.safety_rules=yes"], "safety_rules: expected a list of collision rules"),
        (["algo=ppo", "algo.bc_drawn_rules=[0]"], "algo\\(ppo\\).bc_drawn_rules: expected a list of collision rules"),
        (["algo=ppo", "algo.bc_scenes=0"], "algo\\(ppo\\).bc_scenes must be an int >= 1"),
        (["eval.rules=[]"], "eval.rules: expected a non-empty list"),
        (["eval.algorithms=[]"], "eval.algorithms: expected a non-empty list"),
        (["eval.repair=maybe"], "eval.repair: expected true or false, got 'maybe'"),
        (["eval.max_inputs=-1"], "eval.max_inputs: expected an int >= 1 or null, got -1"),
        (["eval.jobs=0"], "eval.jobs: expected 'auto' or an int >= 1, got 0"),
        (["eval.jobs=some"], "eval.jobs: expected 'auto' or an int >= 1, got 'some'"),
        (["algo=ppo", "algo.bc_rows=-5"], "algo\\(ppo\\).bc_rows must be an int >= 1 or None, got -5"),
        (["+foo=1"], "unknown top-level key\\(s\\) \\['foo'\\]"),
        (["algo=ppo", "dtype=float64"], "dtype: algo=ppo runs in float32 only"),
        (["algo=knn", "scenario=mission"], "algo=knn runs under \\['progressing', 'world'\\]"),
        (["algo=knn", "scenario.discrete=true"], "\\['discrete'\\] only apply to a planner's algo.task=scenario"),
        (["algo=random", "algo.nulls=sideways"], "nulls must be one of \\['jammer', 'random'\\]"),
        (["threads=0"], "threads: threads must be 'auto' or an int >= 1, got 0"),
        (["links=some"], "links: expected one of \\['routed', 'all'\\]"),
        (["geometry.timeslots=1"], "geometry: GeometryConfig.timeslots must be an int >= 2"),
        (["algo=ppo", "+algo.seed=3"], "algo.seed: the run's seed is the top-level key"),
        (["radio.distance_floor_m=-1"], "distance_floor_m must be a finite number > 0 or None"),
        (["teacher=gradient"], "teacher: expected one of \\['auto', 'ga', 'cmaes', 'exhaustive'\\]"),
        (["algo=exhaustive", "algo.task=scenario"], "the exhaustive search plans one-epoch finals on the target grid"),
        (["algo=cmaes", "algo.budget=500"], "budget=500 leaves nothing for CMA-ES after 10 GA generations"),
        (
            ["algo=cmaes", "algo.by_rule.rule2.budget=300"],
            "budget=300 leaves nothing for CMA-ES after 5 GA generations",
        ),  # rule 2's
        (
            ["algo=cmaes", "+algo.by_rule.rule4.sigma0=0.1"],
            "by_rule: keys are \\['rule1', 'rule2', 'rule3'\\], got 'rule4'",
        ),
        (["algo=cmaes", "+algo.by_rule.rule2.colour=1"], "by_rule.rule2: unknown setting\\(s\\) \\['colour'\\]"),
        (["algo=cmaes", "+algo.by_rule.rule2.sigma0=3"], "sigma0 must lie in \\(0, 1\\]"),
        (["algo=cmaes", "algo.by_rule.rule2.repair=-1"], "repair must be an int >= 0, got -1"),
        (["algo=gradient", "algo.task=scenario"], "the gradient planner plans one-epoch finals"),
    ],
)
def test_bad_values_fail_with_a_message_naming_them(overrides, match):
    with pytest.raises(ConfigError, match=match):
        build_run_config(composed(*overrides))


def test_rule_from_the_command_line(tmp_path):
    out = run_cli(
        "train.py",
        "algo=random",
        "rule=2",
        "dataset=small",
        f"artifacts_dir={tmp_path}/a",
        f"hydra.run.dir={tmp_path}/run",
    )
    assert out.returncode == 0, out.stderr
    summary = json.load(open(tmp_path / "run" / "summary.json"))
    assert summary["rule"] == 2 and summary["algo"] == "random" and summary["collision_pct"] > 50


@pytest.mark.parametrize(
    "override, code, match",
    [
        ("rule=4", 2, "configuration error: rule: collision rule must be 1, 2 or 3, got 4"),
        ("algo=pso", 1, "algo/pso"),
        ("rulee=2", 1, "rulee"),
    ],
)
def test_bad_overrides_on_the_command_line(tmp_path, override, code, match):
    out = run_cli("train.py", override, f"hydra.run.dir={tmp_path}/run")
    assert out.returncode == code and match in out.stderr, out.stderr[-2000:]


@pytest.mark.parametrize("launcher", ["basic", "local_parallel", "submitit_local"])
def test_multirun_with_each_launcher(tmp_path, launcher):
    args = [
        "train.py",
        "-m",
        "algo=random,null_to_jammer",
        "rule=1,2",
        "dataset=small",
        f"artifacts_dir={tmp_path}/a",
        f"hydra.sweep.dir={tmp_path}/sweep",
    ]
    if launcher != "basic":
        args.insert(2, f"hydra/launcher={launcher}")
    out = run_cli(*args)
    assert out.returncode == 0, out.stderr[-3000:]
    summaries = sweep_summaries(tmp_path / "sweep")
    assert sorted((s["algo"], s["rule"]) for s in summaries) == [
        ("null_to_jammer", 1),
        ("null_to_jammer", 2),
        ("random", 1),
        ("random", 2),
    ]
    if launcher == "local_parallel":  # joblib runs 2 jobs at once: each gets at most half the cores
        from uavswarm.threads import usable_cores

        assert all(1 <= s["threads"] <= max(1, usable_cores() // 2) for s in summaries), summaries


def test_sharded_data_set_generation_across_jobs(tmp_path):
    out = run_cli(
        "train.py",
        "-m",
        "algo=ga",
        "algo.task=dataset",
        "algo.kind=continuous",
        "algo.generations=2",
        "algo.population=6",
        "algo.shard=0,1",
        "algo.num_shards=2",
        "rule=1",
        f"artifacts_dir={tmp_path}/a",
        f"hydra.sweep.dir={tmp_path}/sweep",
    )
    assert out.returncode == 0, out.stderr[-3000:]
    from uavswarm.learning import datasets as ds

    made = sorted(os.listdir(tmp_path / "a" / "datasets"))
    assert len(made) == 1 and made[0].startswith("continuous_rule1_standard-") and made[0].endswith(".npz"), made
    d = ds.load(str(tmp_path / "a" / "datasets" / made[0]))
    assert len(d) == 2400 and d.spec.ga.population == 6 and d.spec.ga.generations == 2


def test_tiny_end_to_end_evaluate_writes_every_file(tmp_path):
    out = run_cli(
        "evaluate.py",
        "eval.max_inputs=2",
        # rule 3 only (its data set, models and stand-in policy are built here; rule 2 trains on
        # CMA-ES-planned drawn scenes, which test_benchmarks runs: ppo --quick; every rule's rows
        # with the shipped artefacts: test_golden)
        "eval.rules=[3]",
        "eval.small_ppo_iterations=2",
        "eval.small_ppo_envs=128",
        "antenna=two_element",
        "dataset=small",
        f"out_dir={tmp_path}/results",
        f"artifacts_dir={tmp_path}/a",
        f"hydra.run.dir={tmp_path}/run",
    )
    assert out.returncode == 0, out.stderr[-3000:]
    res = tmp_path / "results"
    assert "training a small stand-in" in out.stdout  # it says when it makes missing artefacts
    with open(res / "comparison.csv") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == COLUMNS
    algos = {(int(r["rule"]), r["algorithm"]) for r in rows}
    for rule in (3,):
        for a in ("ga", "knn", "rf", "xgb", "ppo", "random"):
            assert (rule, a) in algos
        assert {(rule, "knn+repair"), (rule, "rf+repair"), (rule, "xgb+repair")} <= algos
    assert all(float(r["collision_pct"]) == 0.0 for r in rows if r["algorithm"] in ("ga", "knn+repair"))
    assert (res / "comparison.md").read_text().startswith("| rule | algorithm | fitness_mean")
    z = np.load(res / "samples.npz")
    for rule in (3,):
        for a in ("ga", "knn", "rf", "xgb", "ppo", "random"):
            assert z[f"{a}_rule{rule}_trajectories"].shape == (48, 6, 4, 2)
            assert z[f"{a}_rule{rule}_jammer"].shape == (48, 2) and z[f"{a}_rule{rule}_fitness"].shape == (48,)
    for fig in (
        "radiation_pattern",
        "trajectories_rule3",
        "ga_fitness",
        "ppo_reward_rule3",
        "mission",
        "adaptive",
    ):
        assert (res / f"{fig}.png").stat().st_size > 10_000, fig


def test_planner_rows_and_samples_in_the_evaluation(tmp_path):
    out = run_cli(
        "evaluate.py",
        "eval.max_inputs=2",
        "eval.rules=[2,3]",
        "eval.algorithms=[ga,cmaes,best,gradient,exhaustive]",
        "eval.figures=false",
        "algo=gradient",
        "algo.starts=2",
        "algo.steps=10",
        f"out_dir={tmp_path}/results",
        f"artifacts_dir={tmp_path}/a",
        f"hydra.run.dir={tmp_path}/run",
    )
    assert out.returncode == 0, out.stderr[-3000:]
    with open(tmp_path / "results" / "comparison.csv") as f:
        rows = {(int(r["rule"]), r["algorithm"]): r for r in csv.DictReader(f)}
    assert set(rows) == {(r, a) for r in (2, 3) for a in ("ga", "cmaes", "best", "gradient", "exhaustive")}
    assert all(float(r["collision_pct"]) == 0.0 for r in rows.values())
    z = np.load(tmp_path / "results" / "samples.npz")
    for rule in (2, 3):  # the best row, scene by scene, at least the grid optimum and CMA-ES
        best = z[f"best_rule{rule}_fitness"]
        assert (best >= z[f"exhaustive_rule{rule}_fitness"] * (1 - 1e-5)).all()
        assert (best >= z[f"cmaes_rule{rule}_fitness"] * (1 - 1e-5)).all()
    grid = torch.tensor([[x, y] for y in (0.0, 20.0, 40.0, 60.0) for x in (60.0, 80.0, 100.0, 120.0)])
    finals = torch.as_tensor(z["exhaustive_rule2_trajectories"][:, -1])  # [48, 4, 2]: on the target grid
    assert float((finals.unsqueeze(-2) - grid).abs().sum(-1).amin(-1).max()) < 1e-3
    assert z["cmaes_rule2_trajectories"].shape == (48, 6, 4, 2) and z["cmaes_rule3_fitness"].shape == (48,)
    made = os.listdir(tmp_path / "a" / "datasets")
    assert any(m.startswith("continuous_hybrid_rule2_") for m in made)  # the cmaes row's own test set
    assert any(m.startswith("continuous_gradient_rule3_") for m in made)
    assert any(m.startswith("continuous_exhaustive_rule3_") for m in made)


def test_a_trained_policy_s_provenance_names_the_command_as_typed(tmp_path):
    """train.py keeps the overrides it was given as the policy's command (a grown world's label is
    not a preset, and algo.position is not in a command rebuilt from the world, so that one would
    train another policy)."""
    args = [
        "algo=mappo",
        "scenario=swarm8_patrol",
        "scenario.n_uavs=4",
        "scenario.label=tiny4_patrol",
        "scenario.scenes=2",
        "rule=1",
        "algo.bc=false",
        "algo.num_envs=8",
        "algo.iterations_random=1",
        "algo.num_steps_per_env=5",
        "algo.logger=none",
        "algo.position=target",
    ]
    out = run_cli("train.py", *args, f"artifacts_dir={tmp_path}/a", f"hydra.run.dir={tmp_path}/run")
    assert out.returncode == 0, out.stderr[-2000:]
    (folder,) = os.listdir(tmp_path / "a" / "ppo")
    prov = json.load(open(tmp_path / "a" / "ppo" / folder / "provenance.json"))
    # (Hydra's own settings, such as hydra.run.dir, are where it writes, not what it trains)
    assert prov["command"] == " ".join(["python train.py", *args, f"artifacts_dir={tmp_path}/a"])


def _rows_but_time(path):
    with open(path) as f:
        return [{k: v for k, v in r.items() if k != "time_per_decision_s"} for r in csv.DictReader(f)]


@pytest.mark.parametrize("world", [False, True], ids=["paper", "world"])
def test_rules_in_worker_processes_give_the_sequential_outputs(tmp_path, world):
    """eval.jobs=2 evaluates the units (a world: the rules) in two worker processes (one thread each
    here, as the sequential run's one thread): the same tables, held-out tables and samples, bit for
    bit."""
    if world:
        common = ["scenario=swarm8_patrol", "scenario.scenes=3", "eval.algorithms=[ga,cmaes]"]
        table = os.path.join("worlds", "swarm8_patrol", "comparison.csv")
    else:
        common = ["eval.max_inputs=2", "eval.rules=[2,3]", "eval.algorithms=[ga,cmaes,exhaustive]"]
        common += ["eval.heldout=[near]", "eval.heldout_scenes=3"]
        table = "comparison.csv"
    res = {}
    for jobs in (1, 2):
        d = tmp_path / f"jobs{jobs}"
        out = run_cli(
            "evaluate.py",
            *common,
            "eval.figures=false",
            f"threads={jobs}",
            f"eval.jobs={jobs}",
            f"out_dir={d}/results",
            f"artifacts_dir={d}/a",
            f"hydra.run.dir={d}/run",
        )
        assert out.returncode == 0, out.stderr[-3000:]
        assert ("in 2 worker processes" in out.stdout) == (jobs == 2)
        res[jobs] = d / "results"
    one, two = res[1], res[2]
    rows = _rows_but_time(one / table)
    assert len(rows) >= 6 and rows == _rows_but_time(two / table)
    if not world:
        assert _rows_but_time(one / "heldout" / "near" / "comparison.csv") == _rows_but_time(
            two / "heldout" / "near" / "comparison.csv"
        )
    a, b = (np.load(r / os.path.dirname(table) / "samples.npz") for r in (one, two))
    assert sorted(a.files) == sorted(b.files) and all(np.array_equal(a[k], b[k]) for k in a.files)
    with open(two / os.path.dirname(table) / "timing.csv") as f:
        timing = [r for r in csv.DictReader(f) if r["rule"]]
    assert timing and all(r["kept"] == "False" and float(r["wall_s"]) > 0 for r in timing)  # made in this run


def test_a_failed_worker_names_its_unit_and_keeps_the_finished_units(tmp_path):
    out = run_cli(
        "evaluate.py",
        "eval.max_inputs=2",
        "eval.rules=[2,3]",
        "eval.algorithms=[ga,exhaustive]",  # the exhaustive search refuses an array antenna
        "antenna=uca6",
        "eval.figures=false",
        "threads=2",
        "eval.jobs=2",
        f"out_dir={tmp_path}/results",
        f"artifacts_dir={tmp_path}/a",
        f"hydra.run.dir={tmp_path}/run",
    )
    assert out.returncode != 0
    # the GA's units go first (the costlier), so both finish; the first failure is rule 3's grid
    assert "evaluating rule 3, exhaustive in a worker process failed" in out.stderr
    assert "an ArrayAntenna's gains follow each link's weights" in out.stderr
    assert sorted(os.listdir(tmp_path / "results" / ".rows")) == ["rule2_ga.pkl", "rule3_ga.pkl"]
