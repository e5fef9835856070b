"""What the supervised learners (algo=knn | rf | xgb) share: fit on the rule's discrete GA data
set, save under the configuration's fingerprint, score on the test set, and plan for evaluation."""

from __future__ import annotations

import dataclasses
import os

from uavswarm._io import build_lock
from uavswarm.learning.sl import SLConfig, SwarmRegressor
from uavswarm.workflows import artifacts
from uavswarm.workflows.evaluation import Plan


def sl_config(run, learner: str) -> SLConfig:
    return SLConfig(
        learner=learner,
        device="cuda" if run.device.startswith("cuda") else "cpu",
        seed=run.seed,
        **dataclasses.asdict(run.params_for(learner)),
    )


def fit(run, learner: str, rule: int, log, data=None) -> tuple[SwarmRegressor, str]:
    """Fit the learner on the rule's discrete data set (``data``, loaded when None) and save it;
    returns (model, path)."""
    data = artifacts.training_set(run, rule, log) if data is None else data
    data.check_world(run.world())
    path = artifacts.model_path(run, learner, rule, data)
    log(f"[{learner}] fitting on {len(data):,} rows ({os.path.basename(data.path)}) for rule {rule}")
    model = SwarmRegressor(sl_config(run, learner)).fit(data, progress=True)
    model.meta["key"] = os.path.basename(path)
    model.save(path)
    log(f"[{learner}] fitted in {model.meta['fit_seconds']:.1f} s -> {path}")
    return model, path


def load_or_fit(run, learner: str, rule: int, log, small: bool | None = None) -> SwarmRegressor:
    """The trained model of this configuration (found by its fingerprint), fitted first when missing."""
    data_small = run.dataset == "small" or run.eval.quick if small is None else small
    data = artifacts.training_set(run, rule, log, small=data_small)
    path = artifacts.model_path(run, learner, rule, data)
    if os.path.exists(path):
        return SwarmRegressor.load(path, expect_rule=rule, expect_world=run.world())
    with build_lock(artifacts.lock_dir(run), os.path.basename(path), f"the {learner} model of rule {rule}", log):
        if os.path.exists(path):  # fitted by another process while this one waited
            return SwarmRegressor.load(path, expect_rule=rule, expect_world=run.world())
        log(f"[{learner}] no trained model at {path}: fitting it with this configuration")
        return fit(run, learner, rule, log, data)[0]


# -- worlds beyond the paper ----------------------------------------------------------------------
#: the teacher of a world's data set under teacher=auto: CMA-ES beats the GA in every world's table
WORLD_AUTO_TEACHER = "cmaes"


def world_teacher(run) -> str:
    t = WORLD_AUTO_TEACHER if run.teacher == "auto" else run.teacher
    if t == "exhaustive":
        raise ValueError(
            "teacher=exhaustive: the exhaustive search plans the paper's discrete grid; a data set of "
            "drawn scenes (a world's, or the paper PPO's drawn set, algo.bc_drawn_rules) is taught by ga or cmaes"
        )
    return t


def world_dataset_path(run, rule: int, world=None) -> tuple[str, dict]:
    """Where the data set of this rule of ``world`` (default: the run's world scenario; the
    paper PPO's drawn set passes ``WorldConfig.paper``) lives, and the spec its name fingerprints."""
    from uavswarm._fingerprint import fingerprint

    w = run.scenario_params if world is None else world
    teacher = world_teacher(run)
    world = {
        k: v
        for k, v in w.to_dict().items()
        if k not in ("scenes", "inputs", "label", "jammer_obs", "bearing_noise_deg")
    }
    from uavswarm.planners.optimize import planner_to_dict

    spec = {
        "world": world,
        "rule": rule,
        "teacher": teacher,
        "seed": run.seed,
        "models": run.world(),
        "planner": planner_to_dict(artifacts.planner_of(run, teacher, rule)),
    }
    name = f"{w.label}_rule{rule}_{teacher}-{fingerprint(spec, 10)}.npz"
    return os.path.join(run.artifacts_dir, "worlds", name), spec


def world_model_path(run, learner: str, rule: int) -> str:
    from uavswarm._fingerprint import fingerprint

    data_path, _ = world_dataset_path(run, rule)
    key = fingerprint(
        {
            "learner": learner,
            "params": dataclasses.asdict(run.params_for(learner)),
            "seed": run.seed,
            "dataset": os.path.basename(data_path),
        },
        10,
    )
    return os.path.join(run.artifacts_dir, "models", f"{run.scenario_params.label}_{learner}_rule{rule}-{key}.pkl")


def world_training_set(run, rule: int, log, world=None):
    """The data set of the rule of ``world`` (default: the run's world scenario), found by its
    fingerprint, else made: drawn scenes taught by the planner, resumable from ``<path>.parts/``."""
    from uavswarm.learning.world_datasets import WorldDataset, world_dataset

    path, _ = world_dataset_path(run, rule, world)
    if os.path.exists(path):
        return WorldDataset.load(path)
    w, teacher = (run.scenario_params if world is None else world), world_teacher(run)
    with build_lock(artifacts.lock_dir(run), os.path.basename(path), f"the {w.label} data set of rule {rule}", log):
        if os.path.exists(path):  # built by another process while this one waited
            return WorldDataset.load(path)
        log(f"[world] building {path}: {w.train_scenes} scenes of {w.label} taught by {teacher} (rule {rule})")
        return world_dataset(
            w,
            rule,
            artifacts.planner_of(run, teacher, rule),
            rows=w.train_scenes,
            radio=run.radio,
            geometry=run.geometry,
            seed=run.seed,
            links=run.links,
            continuous_rule3=run.continuous_rule3,
            path=path,
            teacher=teacher,
        )


def _train_world(run, learner: str, run_dir: str, log) -> dict:
    from uavswarm.problems.metrics import plan_metrics
    from uavswarm.workflows.scenarios.world import problems

    data = world_training_set(run, run.rule, log)
    path = world_model_path(run, learner, run.rule)
    log(f"[{learner}] fitting on {len(data):,} scenes of {run.scenario_params.label} for rule {run.rule}")
    model = SwarmRegressor(sl_config(run, learner)).fit_world(data, progress=True)
    model.meta["key"] = os.path.basename(path)
    model.save(path)
    prob = problems(run, run.rule)
    finals, per = model.plan_world(prob)
    s = plan_metrics(prob, finals, seconds=per * prob.n_scenarios)["summary"]
    log(
        f"[{learner}] {run.scenario_params.label} rule {run.rule} on its test scenes: mean F {s['fitness_mean']:.3e}, "
        f"collisions {s['collision_pct']:.1f} % -> {path}"
    )
    return {"model": path, "fit_s": model.meta["fit_seconds"], **{"test_" + k: v for k, v in s.items()}}


def make_plan_problem(learner: str):
    """A world's rows: the model fitted on that world's data set (``python train.py algo=<learner>
    scenario=<label> rule=R``) and, under rules 2-3, the same through the safety layer;
    None when no such model exists (the row is left out and the command named)."""

    def plan_problem(run, prob):
        if run.scenario != "world":
            raise ValueError(f"{learner} plans a world's problems with scenario=world (a preset)")
        path = world_model_path(run, learner, prob.rule)
        if not os.path.exists(path):
            return None
        from uavswarm.workflows.config import world_dict

        world = world_dict(run.radio, run.scenario_params.geometry(run.geometry), run.links, run.continuous_rule3)
        model = SwarmRegressor.load(
            path, expect_rule=prob.rule, expect_world=world
        )  # the world's (scaled, 3-D) geometry
        out = {learner: Plan(*model.plan_world(prob))}
        if run.eval.repair and prob.rule > 1:
            out[learner + "+repair"] = Plan(*model.plan_world(prob, repair=True))
        return out

    return plan_problem


def make_train(learner: str):
    def train(run, run_dir: str, log) -> dict:
        if run.scenario == "world":
            return _train_world(run, learner, run_dir, log)
        model, path = fit(run, learner, run.rule, log)
        model.save(os.path.join(run_dir, os.path.basename(path)))
        test = artifacts.test_set(run, run.rule, log)
        from uavswarm.learning.sl import evaluate_learner

        s = evaluate_learner(model, test)["summary"]
        log(
            f"[{learner}] rule {run.rule} on the test set: mean F {s['fitness_mean']:.3e}, "
            f"collisions {s['collision_pct']:.1f} %"
        )
        return {"model": path, "fit_s": model.meta["fit_seconds"], **{"test_" + k: v for k, v in s.items()}}

    return train


def make_plan(learner: str):
    def plan(ctx) -> dict:
        model = load_or_fit(ctx.run, learner, ctx.rule, ctx.log)
        model.check_features(ctx.test.feature_names)
        out = {}
        finals, per = model.plan(ctx.problem)
        out[learner] = Plan(finals, per)
        if ctx.repair_rows:
            out[learner + "+repair"] = Plan(*model.plan(ctx.problem, repair=True))
        return out

    return plan
