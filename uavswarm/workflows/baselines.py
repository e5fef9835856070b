"""What the baselines share: plan the test set's problems, and score them on it for train.py."""

from __future__ import annotations

import json

from uavswarm.problems.metrics import plan_metrics
from uavswarm.workflows import artifacts
from uavswarm.workflows.evaluation import Plan


def make_train(name: str, plan_fn):
    def train(run, run_dir: str, log) -> dict:
        test = artifacts.test_set(run, run.rule, log)
        test.check_world(run.world())
        prob, ga_finals = test.to_problem(run.dtype)
        plan: Plan = plan_fn(run, prob)
        out = plan_metrics(
            prob,
            plan.finals,
            reference_finals=ga_finals,
            nulls=plan.nulls,
            trajectory=plan.trajectory,
            seconds=plan.seconds_per_decision * prob.n_scenarios,
        )["summary"]
        log(f"[{name}] rule {run.rule}: {json.dumps(out)}")
        return out

    return train
