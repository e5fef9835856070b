"""algo=null_to_jammer: no planning; the formation advances one cell, every null at the jammer."""

from __future__ import annotations

from dataclasses import dataclass

from uavswarm.planners.scenarios import null_to_jammer
from uavswarm.workflows.baselines import make_train
from uavswarm.workflows.evaluation import Plan


@dataclass(frozen=True)
class Params:
    """No parameters."""


def plan_problem(run, prob) -> Plan:
    sol = null_to_jammer(prob, dtype=prob.starts.dtype)
    return Plan(sol.finals, sol.seconds / prob.n_scenarios)


def plan(ctx) -> dict:
    return {"null_to_jammer": plan_problem(ctx.run, ctx.problem)}


train = make_train("null_to_jammer", plan_problem)
