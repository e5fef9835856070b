"""One configuration reaches every stage: a changed antenna or path-loss exponent changes the
data sets, the environment, the artefact names; loading under another configuration fails;
and the YAML files cannot drift from the dataclasses they mirror."""

import dataclasses
import math
import os

import numpy as np
import pytest
import torch
import yaml

from benchmarks import reference
from uavswarm import RadioConfig
from uavswarm._io import ArtifactError
from uavswarm.learning.env import EnvConfig, SwarmEnvCore
from uavswarm.learning.sl import SLConfig, SwarmRegressor
from uavswarm.physics.antenna import OmniPattern, pattern_from_name
from uavswarm.physics.geometry import GeometryConfig
from uavswarm.workflows import artifacts, registry
from uavswarm.workflows.algorithms import ppo
from uavswarm.workflows.config import EvalConfig, RunConfig, build_run_config

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CONF = os.path.join(ROOT, "conf")
STANDARD = RadioConfig.preset("standard")
VARIANTS = {
    "standard": STANDARD,
    "omni": STANDARD.replace(uav_antenna=OmniPattern()),
    "pl3.5": STANDARD.replace(pl_exponent=3.5),
}


def reference_epoch_fitness(starts, finals, jam, cfg, timeslots=6):
    """Mean F over the linear blend, nulls at the jammer, from the per-sample reference."""
    total = 0.0
    for t in range(timeslots):
        u = t / (timeslots - 1)
        pos = [(s[0] + u * (f[0] - s[0]), s[1] + u * (f[1] - s[1])) for s, f in zip(starts, finals)]
        total += reference.link_metrics(pos, [reference.bearing(p, jam) for p in pos], jam, cfg)[4]
    return total / timeslots


def tiny_run(tmp_path, radio, **kw):
    params = registry.algorithm("ga").params(population=4, generations=1)
    return RunConfig(algo="ga", params=params, radio=radio, rule=2, artifacts_dir=str(tmp_path / "a"), **kw)


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """The small discrete data set of rule 2 under each radio variant (a 1-generation GA)."""
    tmp = tmp_path_factory.mktemp("cfg")
    out = {}
    for name, radio in VARIANTS.items():
        run = tiny_run(tmp, radio)
        spec = artifacts.dataset_spec(run, 2, "discrete", small=True)
        data = artifacts.find_or_make(run, spec, lambda *a: None, "test set", progress=False)
        out[name] = (run, data)
    return out


def test_a_changed_radio_changes_the_stored_data_set_and_its_name(made):
    names = {name: os.path.basename(d.path) for name, (_, d) in made.items()}
    assert len(set(names.values())) == 3 and all(n.startswith("discrete_small_rule2_standard-") for n in names.values())
    fits = {name: np.asarray(d.fitness) for name, (_, d) in made.items()}
    assert not np.allclose(fits["standard"], fits["omni"]) and not np.allclose(fits["standard"], fits["pl3.5"])
    # each stored fitness is that of the stored plan under that variant's model (independent
    # reference); plans where two UAVs meet at a timeslot are skipped: the bearing of a pair at
    # distance 0 is undefined, and the kernel and the reference break that tie differently
    for name, (_run, d) in made.items():
        assert d.spec.radio == VARIANTS[name]
        checked = 0
        for row in range(0, len(d), 499):
            f = d.features[row].astype(np.float64)
            starts = [tuple(f[2 + 2 * i : 4 + 2 * i]) for i in range(4)]
            finals = [tuple(d.targets[row, 2 * i : 2 * i + 2].astype(np.float64)) for i in range(4)]
            traj = [
                [(s[0] + t / 5 * (e[0] - s[0]), s[1] + t / 5 * (e[1] - s[1])) for s, e in zip(starts, finals)]
                for t in range(6)
            ]
            if min(math.dist(p[i], p[j]) for p in traj for i in range(4) for j in range(i + 1, 4)) < 1e-3:
                continue
            ref = reference_epoch_fitness(starts, finals, tuple(f[:2]), VARIANTS[name])
            assert float(d.fitness[row]) == pytest.approx(ref, rel=1e-4), (name, row)
            checked += 1
        assert checked >= 10, name


def test_a_changed_radio_reaches_the_environment():
    starts = ((5.0, 5.0), (5.0, 55.0), (55.0, 5.0), (55.0, 55.0))
    obs, rewards = {}, {}
    for name, radio in VARIANTS.items():
        core = SwarmEnvCore(
            EnvConfig(
                num_envs=3,
                radio=radio,
                random_starts=False,
                random_jammer=False,
                fixed_starts=starts,
                fixed_jammer=(30.0, 500.0),
            )
        )
        assert core.radio == radio
        obs[name] = core.observations()["policy"][0]
        a = torch.tensor([[-0.5, -0.8, -0.5, 0.8, 0.5, -0.8, 0.5, 0.8]] * 3)
        rewards[name] = float(core.step(a)[0][0])
        finals = [(60 + (a[0, 2 * i] + 1) * 30, (a[0, 2 * i + 1] + 1) * 30) for i in range(4)]
        finals = [(float(x), float(y)) for x, y in finals]
        ref = math.log10(1 + reference_epoch_fitness(list(starts), finals, (30.0, 500.0), radio))
        assert rewards[name] == pytest.approx(ref, rel=2e-5), name
    for name in ("omni", "pl3.5"):
        assert rewards[name] != pytest.approx(rewards["standard"], rel=1e-3)
        assert not torch.allclose(obs[name][-12:], obs["standard"][-12:])  # the link-capacity features
    assert EnvConfig(radio="released").radio == RadioConfig.preset("released")  # a name is shorthand


def test_model_and_policy_paths_follow_the_configuration(made):
    paths, keys = set(), set()
    for _name, (run, d) in made.items():
        paths.add(artifacts.model_path(run, "knn", 2, d))
        keys.add(ppo.policy_key(run, 2, ppo.Params(), d.spec.fingerprint()))
    assert len(paths) == 3 and len(keys) == 3
    run, d = made["standard"]
    # the seed and the learner's parameters are part of the key too
    assert artifacts.model_path(dataclasses.replace(run, seed=1), "knn", 2, d) != artifacts.model_path(run, "knn", 2, d)
    knn5 = dataclasses.replace(run, algo="knn", params=registry.algorithm("knn").params(k=5))
    assert artifacts.model_path(knn5, "knn", 2, d) != artifacts.model_path(run, "knn", 2, d)


def test_loading_under_another_configuration_fails_naming_both(made, tmp_path):
    run_omni, d_omni = made["omni"]
    model = SwarmRegressor(SLConfig(learner="knn", k=2)).fit(d_omni)
    path = model.save(str(tmp_path / "knn.pkl"))
    SwarmRegressor.load(path, expect_world=run_omni.world())  # its own configuration: fine
    run_std, d_std = made["standard"]
    with pytest.raises(
        ArtifactError,
        match=r"made under radio=standard \(uav_antenna=\{'pattern': 'omni'.*"
        r"but this run uses radio=standard \[fingerprint",
    ):
        SwarmRegressor.load(path, expect_world=run_std.world())
    with pytest.raises(ArtifactError, match="GA data set .* was made under .*pl_exponent=3.5"):
        made["pl3.5"][1].check_world(run_std.world())


def test_the_run_seed_and_dtype_reach_the_stages(tmp_path):
    run = build_run_config({"algo": {"name": "ppo"}, "seed": 7, "rule": 3})
    assert run.params.ppo_config(run.seed).seed == 7
    assert ppo.env_config(run, 3, run.params).seed == 7 and ppo.env_config(run, 3, run.params).safety_layer
    from uavswarm.workflows.learners import sl_config

    knn = build_run_config({"algo": {"name": "knn", "k": 3}, "seed": 4})
    assert sl_config(knn, "knn") == SLConfig(learner="knn", k=3, seed=4)
    f64 = build_run_config({"dtype": "float64"})
    spec = artifacts.dataset_spec(f64, 2, "continuous")
    assert (
        spec.dtype == "float64"
        and spec.fingerprint() != artifacts.dataset_spec(RunConfig(), 2, "continuous").fingerprint()
    )
    prob = spec.problem(torch.zeros(1, 4, 2), torch.zeros(1, 2))
    assert prob.starts.dtype == torch.float64


# ----------------------------------------------------------------------------------------------
# one source of defaults: Hydra composes every option from the code; conf/ holds presets only


def _yaml(*parts):
    with open(os.path.join(CONF, *parts)) as f:
        return yaml.safe_load(f)


def _compose(*overrides):
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from uavswarm.workflows.config import register_configs

    register_configs()
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        return OmegaConf.to_container(compose("config", overrides=list(overrides)), resolve=False)


def test_every_option_composes_to_the_codes_defaults():
    """algo=<name> and scenario=<name> give their dataclass's defaults, radio=<preset> the preset,
    antenna=<pattern> the pattern's defaults, and the default composition the default RunConfig's
    geometry and evaluation settings: Hydra reads them from the code, so nothing can drift."""
    for name, entry in registry.ALGORITHMS.items():
        scenario = "world" if "progressing" not in entry.scenarios else "progressing"
        run = build_run_config(_compose(f"algo={name}", f"scenario={scenario}"))
        assert run.params == entry.params(), name
    for name, entry in registry.SCENARIOS.items():
        assert build_run_config(_compose("algo=ga", f"scenario={name}")).scenario_params == entry.params(), name
    for preset in RadioConfig.PRESETS:
        assert build_run_config(_compose(f"radio={preset}")).radio == RadioConfig.preset(preset), preset
    for pattern in ("null_steering", "omni", "two_element", "array"):
        assert build_run_config(_compose(f"antenna={pattern}")).radio.uav_antenna == pattern_from_name(pattern)
    run = build_run_config(_compose())
    assert run.geometry == GeometryConfig() and run.eval == EvalConfig() and run.radio == RadioConfig.preset("standard")
    # and a command line still sets any key by name
    run = build_run_config(_compose("algo=knn", "algo.k=5", "radio.pl_exponent=3.0", "geometry.max_speed_mps=25"))
    assert (run.params.k, run.radio.pl_exponent, run.geometry.max_speed_mps) == (5, 3.0, 25.0)


def test_conf_holds_presets_only():
    """No yaml repeats a registry entry's or a pattern's defaults: each file left is a preset that
    extends one option and changes some of its values."""
    assert sorted(os.listdir(CONF)) == ["antenna", "config.yaml", "hydra", "scenario"]
    top = _yaml("config.yaml")
    assert "geometry" not in top and "eval" not in top
    for f in sorted(os.listdir(os.path.join(CONF, "scenario"))):
        preset = f[:-5]
        assert preset not in registry.SCENARIOS, f"conf/scenario/{f} repeats a registry entry"
        values = _yaml("scenario", f)
        assert values.pop("defaults")[0] == "world", f
        assert values.get("label") == preset, f"{f}: its label names its results folder"
        run = build_run_config(_compose("algo=ga", f"scenario={preset}"))
        assert run.scenario == "world" and run.scenario_params != registry.scenario("world").params(), f
        assert run.scenario_params.label == preset
    values = _yaml("antenna", "uca6.yaml")
    assert values.pop("defaults")[0] == "array"
    uca = build_run_config(_compose("antenna=uca6")).radio.uav_antenna
    assert uca == pattern_from_name("array", layout="uca", elements=6) != pattern_from_name("array")


@pytest.mark.parametrize("rule", [1, 2, 3])
def test_the_shipped_policies_are_those_of_the_default_configuration(rule):
    """evaluate.py finds a shipped policy for every rule without training (its key is the one the
    default configuration computes), and its provenance names the command, the world and what
    behaviour cloning learnt from: under rule 2 CMA-ES's plans of drawn scenes, under rules 1 and 3
    the discrete set of the exact grid optimum."""
    import json

    run = RunConfig(rule=rule)
    p = ppo.Params()
    bc = ppo._bc_fingerprint(run, rule, p, False)
    if rule == 2:
        assert ppo.bc_world(run, rule, p).label == "paper" and bc.startswith("paper_rule2_cmaes-")
    else:
        assert bc == artifacts.training_spec(run, rule, small=False).fingerprint()
        assert artifacts.training_spec(run, rule, small=False).teacher == run.teacher_for(rule) == "exhaustive"
    key = ppo.policy_key(run, rule, p, bc)
    folder = os.path.join(artifacts.ASSETS, "ppo", artifacts.ppo_dir_name(rule, "standard", key))
    assert artifacts.find_ppo(dataclasses.replace(run, artifacts_dir="/nonexistent"), rule, key) == folder
    with open(os.path.join(folder, "provenance.json")) as f:
        prov = json.load(f)
    assert prov["key"] == key and prov["command"] == f"python train.py algo=ppo rule={rule} seed=0"
    assert prov["bc_dataset"] == bc
    from uavswarm._fingerprint import fingerprint

    made = ppo.Params(**{k: tuple(v) if isinstance(v, list) else v for k, v in prov["params"].items()})
    # every setting the default's, the logger aside (where it logged does not change the policy)
    assert fingerprint(prov["world"]) == run.world_fingerprint() and dataclasses.replace(made, logger=p.logger) == p
    policy, _ = ppo.load(folder, run)
    assert policy(torch.zeros(1, 30)).shape == (1, 8)


@pytest.mark.parametrize("rule", [1, 2, 3])
def test_a_shipped_policy_reloaded_reproduces_its_table_row(rule, tmp_path):
    """The evaluation's PPO row (the executed plans: through the safety layer under rules 2-3) of
    the shipped policy, re-loaded from its TorchScript file, is the row its training measured
    (``provenance.json``'s test_row, scored right after the export) to float tolerance, on the
    authors' 100 scenes x 24 orderings, with 0 % collisions under rules 2 and 3."""
    import json

    from uavswarm.problems.metrics import plan_metrics
    from uavswarm.workflows.config import EvalConfig
    from uavswarm.workflows.evaluation import EvalContext

    run = RunConfig(
        rule=rule,
        algo="ppo",
        out_dir=str(tmp_path),
        artifacts_dir=str(tmp_path / "none"),
        eval=EvalConfig(figures=False),
    )  # what a fresh clone finds: the shipped policy
    test = artifacts.test_set(run, rule)
    prob, ga_finals = test.to_problem(run.dtype)
    ctx = EvalContext(run, rule, test, prob, ga_finals, str(tmp_path), lambda *_: None)
    plans = ppo.plan(ctx)
    folder = ppo.find_policy(run, rule, lambda *_: None)
    assert folder.startswith(artifacts.ASSETS)
    with open(os.path.join(folder, "provenance.json")) as f:
        row = json.load(f)["test_row"]
    executed = plans["ppo+repair" if rule in ppo.Params().safety_rules else "ppo"]
    s = plan_metrics(prob, executed.finals)["summary"]
    assert row["rows"] == prob.n_scenarios == 2400
    assert s["fitness_mean"] == pytest.approx(row["fitness_mean"], rel=1e-5)
    assert s["collision_pct"] == row["collision_pct"] == (0.0 if rule > 1 else s["collision_pct"])
    # ppo+meet (rules 1-2): the executed plans' closest passes made exact, never below them
    assert ("ppo+meet" in plans) == (rule < 3)
    if rule < 3:
        from uavswarm.problems.epoch import score_finals

        a, b = score_finals(prob, executed.finals), score_finals(prob, plans["ppo+meet"].finals)
        assert bool(b.feasible.all()) and bool((b.rank_key() >= a.rank_key()).all())
        assert float(b.fitness.mean()) > float(a.fitness.mean())


def test_the_cmaes_settings_follow_the_rule_and_every_field_reaches_the_planner():
    from uavswarm.planners.cmaes import CMAESConfig
    from uavswarm.planners.ga import GAConfig
    from uavswarm.planners.optimize import HybridConfig

    run = build_run_config({"algo": {"name": "cmaes"}})
    by_rule = {r: artifacts.planner_of(run, "cmaes", r) for r in (1, 2, 3)}
    assert all(isinstance(c, HybridConfig) for c in by_rule.values())
    assert [type(c.stages[0]) for c in by_rule.values()] == [GAConfig, GAConfig, CMAESConfig]
    assert [c.stages[0].generations for c in list(by_rule.values())[:2]] == [10, 5]
    wide = dict(population=20, sigma0=0.15, restarts="none", active=True)
    assert by_rule[1].stages[1] == CMAESConfig(budget=2550 - 550, **wide) and by_rule[1].repair == 0
    assert by_rule[2].stages[1] == CMAESConfig(budget=1200 - 300, **wide) and by_rule[2].repair == 15
    assert by_rule[3].stages == (CMAESConfig(budget=500, **wide),) and by_rule[3].repair == 40
    assert [c.budget_genes for c in by_rule.values()] == [0, 0, 8]  # rule 3's 500 are for 4 UAVs' 8 genes
    assert [c.budget for c in by_rule.values()] == [2550, 1200, 500]  # about the GA's wall time under every rule
    # the repair enters the planner's record (a data set's fingerprint) only when on
    from uavswarm.planners.optimize import planner_from_dict, planner_to_dict

    assert "repair" not in planner_to_dict(by_rule[1]) and planner_to_dict(by_rule[3])["repair"] == 40
    assert "budget_genes" not in planner_to_dict(by_rule[2]) and planner_to_dict(by_rule[3])["budget_genes"] == 8
    assert all(planner_from_dict(planner_to_dict(c)) == c for c in by_rule.values())
    # one table for every rule, and a per-rule change from the command line's keys
    flat = build_run_config({"algo": {"name": "cmaes", "by_rule": {}}})
    assert artifacts.planner_of(flat, "cmaes", 2) == artifacts.planner_of(flat, "cmaes", 1) == by_rule[1]
    mine = build_run_config({"algo": {"name": "cmaes", "active": False, "by_rule": {"rule3": {"sigma0": 0.2}}}})
    assert artifacts.planner_of(mine, "cmaes", 3).stages[1].sigma0 == 0.2
    assert artifacts.planner_of(mine, "cmaes", 3).stages[1].active is False  # algo.active reaches CMA-ES
    assert artifacts.planner_of(mine, "cmaes", 3).repair == 0  # rule 3's defaults were replaced
    assert artifacts.planner_of(mine, "cmaes", 2).stages[0].generations == 10  # rule 2's table was replaced


@pytest.mark.parametrize("rule", [1, 2, 3])
def test_the_shipped_world_policies_are_found_by_the_worlds_preset(rule):
    """``python evaluate.py scenario=swarm8_patrol`` has a ppo and a ppo_timeslot row under rules 1-3
    on a fresh clone: the shipped policies' keys are the preset's, and they plan the world's scenes
    (the closed loop's under rules 2-3 inside the step's safety layer, with no collision)."""
    import json

    from tests.test_entry_points import composed

    run = build_run_config(composed("scenario=swarm8_patrol", f"rule={rule}", "artifacts_dir=/nonexistent"))
    prob = run.scenario_params.problems(rule, run.radio, run.geometry)
    plans = ppo.plan_problem(run, prob)  # the epoch policy and the closed loop's (algo.mode=timeslot)
    assert set(plans) == {"ppo", "ppo_timeslot"} and plans["ppo"].finals.shape == (50, 8, 2)
    key = ppo.policy_key(run, rule, ppo.Params(), ppo._bc_fingerprint(run, rule, ppo.Params(), False))
    folder = os.path.join(artifacts.ASSETS, "ppo", f"swarm8_patrol_{artifacts.ppo_dir_name(rule, 'standard', key)}")
    with open(os.path.join(folder, "provenance.json")) as f:
        prov = json.load(f)
    assert (
        prov["key"] == key and prov["command"] == f"python train.py algo=ppo scenario=swarm8_patrol rule={rule} seed=0"
    )
    assert prov["scenario"]["label"] == "swarm8_patrol" and prov["params"]["bc"] is True
    assert prov["bc_dataset"] == f"swarm8_patrol_rule{rule}_cmaes-" + prov["bc_dataset"].split("-")[1]
    assert prov["params"]["safety_rules"] == [2, 3]
    assert plans["ppo_timeslot"].trajectory.shape == (50, 6, 8, 2)
    flown = dataclasses.replace(ppo.Params(), mode="timeslot")
    key = ppo.policy_key(run, rule, flown, ppo._bc_fingerprint(run, rule, flown, False))
    folder = os.path.join(artifacts.ASSETS, "ppo", f"swarm8_patrol_{artifacts.ppo_dir_name(rule, 'standard', key)}")
    with open(os.path.join(folder, "provenance.json")) as f:
        prov = json.load(f)
    # rule 1's was trained before the closed loop had a safety layer (its key kept); rules 2-3's inside it
    assert prov["key"] == key and prov["params"]["mode"] == "timeslot"
    assert prov["params"]["safety_rules"] == ([] if rule == 1 else [2, 3])
    if rule > 1:
        from uavswarm.problems.epoch import score_flown

        assert bool(score_flown(prob, plans["ppo_timeslot"].trajectory.to(prob.starts.dtype)).feasible.all())
    assert prov["command"] == f"python train.py algo=ppo scenario=swarm8_patrol algo.mode=timeslot rule={rule} seed=0"


def test_a_policy_trained_inside_the_safety_layer_is_keyed_by_the_repairs_version(monkeypatch):
    """A change of the rule's repair (geometry.REPAIR_VERSION) changes the key of a policy trained
    inside it, so a policy of the old repair is never taken for one of the new; other rules and
    policies trained without the layer keep their keys."""
    from uavswarm.physics import geometry
    from uavswarm.workflows.algorithms import ppo as ppo_mod

    run = RunConfig()
    p, outside = ppo.Params(), ppo.Params(safety_rules=())
    before = {r: ppo.policy_key(run, r, p, "bc") for r in (2, 3)}
    plain3 = ppo.policy_key(run, 3, outside, "bc")
    monkeypatch.setitem(geometry.REPAIR_VERSION, 3, geometry.REPAIR_VERSION[3] + 1)
    assert ppo_mod.REPAIR_VERSION is geometry.REPAIR_VERSION
    assert ppo.policy_key(run, 3, p, "bc") != before[3]
    assert ppo.policy_key(run, 2, p, "bc") == before[2] and ppo.policy_key(run, 3, outside, "bc") == plain3
