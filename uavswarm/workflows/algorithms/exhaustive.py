"""algo=exhaustive: the exact optimum on the discrete target grid (uavswarm.planners.exhaustive), every
K^N plan scored: the teacher of the discrete training sets (``teacher=exhaustive``) and the
``exhaustive`` row of evaluate.py (the best plan with finals on the grid, for each test scene)."""

from __future__ import annotations

from dataclasses import dataclass

from uavswarm.planners.exhaustive import ExhaustiveConfig
from uavswarm.workflows import planners
from uavswarm.workflows.planners import TaskFields


@dataclass(frozen=True)
class Params(TaskFields):
    """What to run: the data set of the rule planned by the exhaustive search (it has no settings)."""

    task: str = "dataset"  # it plans one-epoch finals on the grid: no scenario runs

    def __post_init__(self) -> None:
        self.check_task()
        if self.task == "scenario":
            raise ValueError(
                "task: the exhaustive search plans one-epoch finals on the target grid: use "
                "task=dataset (or evaluate.py's exhaustive row)"
            )

    def planner_config(self, rule: int) -> ExhaustiveConfig:
        return ExhaustiveConfig()


train = planners.train
plan = planners.make_plan("exhaustive")
