"""algo=gradient: multi-start projected Adam on log F through the differentiable kernel, the
collision rules as a growing penalty (uavswarm.planners.gradient): the ``gradient`` row of evaluate.py."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from uavswarm.planners.gradient import GradientConfig
from uavswarm.workflows import planners
from uavswarm.workflows.planners import TaskFields


@dataclass(frozen=True)
class Params(GradientConfig, TaskFields):
    """The gradient planner's settings (``GradientConfig``) and what to run with them."""

    task: str = "dataset"  # it plans one-epoch finals: no scenario runs
    kind: str = "continuous"  # continuous finals: it cannot teach the discrete set

    def __post_init__(self) -> None:
        GradientConfig.__post_init__(self)
        self.check_task()
        if self.kind != "continuous":
            raise ValueError(f"kind: the gradient planner plans continuous finals, got kind={self.kind!r}")
        if self.task == "scenario":
            raise ValueError(
                "task: the gradient planner plans one-epoch finals: use task=dataset (or evaluate.py's gradient row)"
            )

    def planner_config(self, rule: int) -> GradientConfig:
        return GradientConfig(**{f.name: getattr(self, f.name) for f in dataclasses.fields(GradientConfig)})


train = planners.train
plan = planners.make_plan("gradient")
