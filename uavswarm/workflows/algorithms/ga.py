"""algo=ga: the batched GA. ``train`` runs the configured scenario, or builds a data set with the
GA as teacher (``algo.task=dataset``); ``plan`` gives the test set's own GA finals (the
paper-budget GA row)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from uavswarm.learning.datasets import seconds_per_run
from uavswarm.planners.ga import GAConfig
from uavswarm.planners.gradient import GradientConfig
from uavswarm.planners.optimize import HybridConfig
from uavswarm.workflows import planners
from uavswarm.workflows.evaluation import Plan
from uavswarm.workflows.planners import TaskFields


@dataclass(frozen=True)
class Params(GAConfig, TaskFields):
    """The GA's settings (``GAConfig``), what to run with them, and the polish switch."""

    #: polish the GA's best plan by gradient ascent through the kernel (one-epoch finals problems)
    polish: bool = False
    polish_steps: int = 50

    def __post_init__(self) -> None:
        GAConfig.__post_init__(self)
        self.check_task()
        GradientConfig(starts=0, steps=self.polish_steps)  # validates

    def ga_config(self) -> GAConfig:
        return GAConfig(**{f.name: getattr(self, f.name) for f in dataclasses.fields(GAConfig)})

    def planner_config(self, rule: int):
        if not self.polish:
            return self.ga_config()
        return HybridConfig(stages=(self.ga_config(),), polish=GradientConfig(starts=0, steps=self.polish_steps))


train = planners.train
plan_problem = planners.make_plan_problem("ga")


def plan(ctx) -> dict:
    # the polished GA plans the test set itself; a held-out set has no GA test set: planned now
    if ctx.run.params_for("ga").polish or ctx.heldout:
        return planners.make_plan("ga")(ctx)
    return {"ga": Plan(ctx.ga_finals, seconds_per_run(ctx.test, ctx.log))}
