"""algo=best: the best planner, CMA-ES (``algo=cmaes``'s settings, rule by rule) started from the
best of the formation-keeping plan, the exact grid optimum and the pile-ups
(``uavswarm.planners.seeds``), so that scene by scene its plan is never below any of them: the
``best`` row of evaluate.py."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from uavswarm.planners.optimize import HybridConfig
from uavswarm.planners.seeds import check_seeds
from uavswarm.workflows import planners
from uavswarm.workflows.algorithms import cmaes


@dataclass(frozen=True)
class Params(cmaes.Params):
    """``algo=cmaes``'s settings and the plans it starts from (``seeds``, names of
    ``uavswarm.planners.seeds.SEEDS``; the formation-keeping plan is always one)."""

    task: str = "dataset"  # it plans one-epoch continuous finals: no scenario runs
    kind: str = "continuous"
    seeds: tuple = ("grid", "pileup")

    def __post_init__(self) -> None:
        object.__setattr__(self, "seeds", check_seeds(self.seeds))
        cmaes.Params.__post_init__(self)
        if self.kind != "continuous" or self.task != "dataset":
            raise ValueError(
                "the best planner plans one-epoch continuous finals (its seeds are continuous plans): "
                f"use task=dataset kind=continuous (or evaluate.py's best row), got task={self.task!r} "
                f"kind={self.kind!r}"
            )

    def planner_config(self, rule: int) -> HybridConfig:
        cfg = cmaes.Params.planner_config(self, rule)
        if not isinstance(cfg, HybridConfig):
            cfg = HybridConfig(stages=(cfg,))
        return dataclasses.replace(cfg, seeds=self.seeds)


train = planners.train
plan = planners.make_plan("best")
