"""algo=waypoints: the best planner's plan (``algo=best``), then every timeslot's positions as
genes: CMA-ES over the UAVs' waypoints at t = 1..T-1 (``planners.scenarios.progressing`` with
``per_timeslot=True``: each step clipped to the speed limit, the last in the target cell, the rule
checked on the flown paths), started from the straight paths to the best plan's finals. CMA-ES
scores its initial mean, so scene by scene the plan is never below ``best``'s.

A finals-only plan flies straight lines, so its formation is the one it ends in only at the
epoch's end; with waypoints the swarm can form up early and hold the formation on the way (under
rules 1-2, meet at several timeslots). The closed-loop agents move timeslot by timeslot too; this
is the planner that does so with the jammers' future known.

Its plans are trajectories, which a data set of finals cannot hold: it is not a teacher. Its row
of ``evaluate.py`` plans each distinct scene of the test set once (the 24 orderings of a scene are
one) from the ``best`` row's plan, and every ordering gets that scene's paths, renumbered."""

from __future__ import annotations

from dataclasses import dataclass, field

import torch

from uavswarm._checks import check_by_rule
from uavswarm.planners.cmaes import CMAESConfig
from uavswarm.planners.exhaustive import relabelled, relabellings
from uavswarm.planners.scenarios import progressing
from uavswarm.workflows import planners
from uavswarm.workflows.baselines import make_train
from uavswarm.workflows.evaluation import Plan


def by_rule_defaults() -> dict:
    # rules 2-3: a step of 0.01 of the box. The best plans there sit at the rule's limit (the chain
    # seed's lines, docs/planners.md), and a 0.05 step left most candidates breaking it:
    # measured on the authors' 100 scenes, standard rule 2 2.08e15 -> 2.94e15, rule 3 1.84e11 ->
    # 3.07e11; released rule 2 the same, rule 3 5.61e7 -> 5.52e7; rule 1 keeps 0.05 (3.29e15 / 3.24e15)
    return {"rule2": {"sigma0": 0.01}, "rule3": {"budget": 10000, "sigma0": 0.01}}


@dataclass(frozen=True)
class Params:
    """The waypoint search: CMA-ES evaluations per scene and its initial step (a fraction of
    the corridor box's side), and per collision rule the values that differ (``by_rule``:
    "rule1" .. "rule3" -> {"budget" | "sigma0": value}). The defaults: the GA's budget of 2,500
    evaluations, and 10,000 under rule 3, where the released preset's plans gain most from more
    (measured: docs/planners.md); sigma0 = 0.05 kept the finals in the target cell where 0.1 did
    worse, and under rules 2-3 0.01 (the plans it starts from sit at the rule's limit)."""

    budget: int = 2500
    sigma0: float = 0.05
    by_rule: dict = field(default_factory=by_rule_defaults)

    def __post_init__(self) -> None:
        object.__setattr__(self, "by_rule", check_by_rule(self.by_rule, ("budget", "sigma0")))
        for rule in (1, 2, 3):
            self.cmaes_config(rule)  # validates every rule's values, by name

    def cmaes_config(self, rule: int) -> CMAESConfig:
        values = {"budget": self.budget, "sigma0": self.sigma0, **self.by_rule.get(f"rule{rule}", {})}
        return CMAESConfig(budget=values["budget"], sigma0=values["sigma0"], restarts="none")


def with_waypoints(run, prob, finals: torch.Tensor, seconds_per_decision: float) -> Plan:
    """The waypoint search from the plans ``finals`` [S, N, 2] of the problems ``prob`` (made in
    ``seconds_per_decision`` each): each distinct scene planned once, its paths given to every
    ordering of it."""
    first, order, rep_of = relabellings(prob)
    sub = prob.subset(first)
    g = torch.Generator(device=run.device).manual_seed(run.seed)
    sol = progressing(
        sub,
        run.params_for("waypoints").cmaes_config(prob.rule),
        generator=g,
        per_timeslot=True,
        seed_finals=finals[first].to(prob.starts.dtype),
        dtype=prob.starts.dtype,
    )
    flown = relabelled(sol.trajectory.to(prob.starts.device), first, order, rep_of)  # [S, T, N, D]
    return Plan(flown[:, -1], seconds_per_decision + sol.seconds / max(1, len(first)), trajectory=flown)


def plan_problem(run, prob) -> Plan:
    first, _, rep_of = relabellings(prob)
    base = planners.make_plan_problem("best")(run, prob.subset(first))
    return with_waypoints(run, prob, base.finals[rep_of], base.seconds_per_decision)


def plan(ctx) -> dict:
    """The row: from the ``best`` row's plans of the same test set (or held-out set)."""
    base = planners.make_plan("best")(ctx)["best"]
    return {"waypoints": with_waypoints(ctx.run, ctx.problem, base.finals, base.seconds_per_decision)}


train = make_train("waypoints", plan_problem)
