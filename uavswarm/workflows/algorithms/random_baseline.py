"""algo=random: finals uniform in the target cell; nulls at the jammer, or uniform random."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from uavswarm.planners.scenarios import random_finals
from uavswarm.workflows.baselines import make_train
from uavswarm.workflows.evaluation import Plan

NULLS = ("jammer", "random")


@dataclass(frozen=True)
class Params:
    #: jammer: every null at the jammer (the position-only strategy); random: one uniform
    #: direction per UAV, held over the epoch
    nulls: str = "jammer"

    def __post_init__(self) -> None:
        if self.nulls not in NULLS:
            raise ValueError(f"nulls must be one of {list(NULLS)}, got {self.nulls!r}")


def plan_problem(run, prob) -> Plan:
    g = torch.Generator().manual_seed(run.seed)
    sol = random_finals(prob, generator=g, nulls=run.params_for("random").nulls, dtype=prob.starts.dtype)
    nulls = sol.nulls if run.params_for("random").nulls == "random" else None
    return Plan(sol.finals, sol.seconds / prob.n_scenarios, nulls)


def plan(ctx) -> dict:
    return {"random": plan_problem(ctx.run, ctx.problem)}


train = make_train("random", plan_problem)
