"""What the supervised learners (algo=knn | rf | xgb) share: fit on the rule's discrete GA data
set, save under the configuration's fingerprint, score on the test set, and plan for evaluation."""

from __future__ import annotations

import dataclasses
import os

from ..sl import SLConfig, SwarmRegressor
from . import artifacts
from .evaluation import Plan


def sl_config(run, learner: str) -> SLConfig:
    return SLConfig(learner=learner, device="cuda" if run.device.startswith("cuda") else "cpu", seed=run.seed,
                    **dataclasses.asdict(run.params_for(learner)))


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
    log(f"[{learner}] no trained model at {path}: fitting it with this configuration")
    return fit(run, learner, rule, log, data)[0]


def make_train(learner: str):
    def train(run, run_dir: str, log) -> dict:
        model, path = fit(run, learner, run.rule, log)
        model.save(os.path.join(run_dir, os.path.basename(path)))
        test = artifacts.test_set(run, run.rule, log)
        from ..sl import evaluate_learner

        s = evaluate_learner(model, test)["summary"]
        log(f"[{learner}] rule {run.rule} on the test set: mean F {s['fitness_mean']:.3e}, "
            f"collisions {s['collision_pct']:.1f} %")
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
