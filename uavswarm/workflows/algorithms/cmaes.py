"""algo=cmaes: batched CMA-ES (uavswarm.planners.cmaes), warm-started by a short GA at the same total
budget by default, optionally polished by gradient ascent: the ``cmaes`` row of evaluate.py and
a teacher for the data sets (``algo.task=dataset``).

The settings depend on the collision rule (chosen with ``benchmarks/planners.py`` at the GA's wall
time; the measurements: docs/planners.md). Rule 1: a short GA (``ga_generations``) and then CMA-ES
with a wide step and a large population (``sigma0``, ``population``, ``active``) at ``budget``
evaluations. Rules 2 and 3: every candidate is scored through ``repair`` push-apart rounds of the
safety layer (constraint handling by repair), which costs time, so they get smaller budgets; rule
3's budget is set for ``budget_genes`` genes and scaled with the swarm's genes. ``by_rule`` holds
the differences from the top-level values: ``~algo.by_rule.rule2`` uses the top-level values for
rule 2 (``algo.by_rule={}`` would merge into it and change nothing), ``algo.by_rule.rule3.repair=0``
turns rule 3's repair off, and ``+algo.by_rule.rule1.sigma0=0.2`` adds one for rule 1.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from uavswarm._checks import check_by_rule, require_ints
from uavswarm.planners.cmaes import CMAESConfig
from uavswarm.planners.ga import GAConfig
from uavswarm.planners.gradient import GradientConfig
from uavswarm.planners.optimize import HybridConfig
from uavswarm.workflows import planners
from uavswarm.workflows.planners import TaskFields


def by_rule_defaults() -> dict:
    return {
        "rule2": {"ga_generations": 5, "budget": 1200, "repair": 15},
        "rule3": {"ga_generations": 0, "budget": 500, "repair": 40, "budget_genes": 8},
    }


@dataclass(frozen=True)
class Params(CMAESConfig, TaskFields):
    """CMA-ES's settings (``CMAESConfig``; ``budget`` is the whole run's, warm start included),
    the GA warm start, the polish switch and the per-rule differences (``by_rule``: rule ->
    {field: value}). The defaults are the best measured at the GA's budget of 2,500 evaluations
    per scene (benchmarks/planners.py)."""

    budget: int = 2550
    population: int | None = 20
    sigma0: float = 0.15
    restarts: str = "none"
    active: bool = True
    #: generations of the paper's GA (population 50) before CMA-ES, which starts from its best; 0: none
    ga_generations: int = 10
    polish: bool = False
    polish_steps: int = 50
    #: push-apart rounds of the repair every candidate is scored through (rules 2-3; 0: none;
    #: HybridConfig.repair)
    repair: int = 0
    #: the gene count the CMA-ES budget is set for: a search over G genes gets budget * G /
    #: budget_genes (HybridConfig.budget_genes); 0: the budget as given for any swarm
    budget_genes: int = 0
    #: per collision rule ("rule1" .. "rule3"), the fields that differ from the values above
    by_rule: dict = field(default_factory=by_rule_defaults)

    def __post_init__(self) -> None:
        CMAESConfig.__post_init__(self)
        self.check_task()
        require_ints(self, ("ga_generations", "repair", "budget_genes"), 0)
        GradientConfig(starts=0, steps=self.polish_steps)  # validates
        names = (
            {f.name for f in dataclasses.fields(self)} - {f.name for f in dataclasses.fields(TaskFields)} - {"by_rule"}
        )
        fixed = check_by_rule(self.by_rule, names)
        object.__setattr__(self, "by_rule", fixed)
        if fixed:
            for r in (1, 2, 3):  # every rule's settings are valid
                self.for_rule(r)
        else:
            self._check_budget()

    def for_rule(self, rule: int) -> Params:
        """These settings with the rule's differences applied (and no more per-rule table)."""
        return dataclasses.replace(self, **self.by_rule.get(f"rule{rule}", {}), by_rule={})

    def _check_budget(self) -> None:
        if self.budget <= self._ga_budget():
            raise ValueError(
                f"budget={self.budget} leaves nothing for CMA-ES after {self.ga_generations} GA "
                f"generations ({self._ga_budget()} evaluations)"
            )

    def _ga_budget(self) -> int:
        return 0 if self.ga_generations == 0 else GAConfig().population * (self.ga_generations + 1)

    def cmaes_config(self) -> CMAESConfig:
        return CMAESConfig(
            budget=self.budget - self._ga_budget(),
            population=self.population,
            sigma0=self.sigma0,
            restarts=self.restarts,
            tol_sigma=self.tol_sigma,
            stall_generations=self.stall_generations,
            active=self.active,
        )

    def planner_config(self, rule: int):
        p = self.for_rule(rule)
        stages = ((GAConfig(generations=p.ga_generations),) if p.ga_generations else ()) + (p.cmaes_config(),)
        polish = GradientConfig(starts=0, steps=p.polish_steps) if p.polish else None
        if len(stages) == 1 and polish is None and not p.repair and not p.budget_genes:
            return stages[0]
        return HybridConfig(stages=stages, polish=polish, repair=p.repair, budget_genes=p.budget_genes)


train = planners.train
plan_problem = planners.make_plan_problem("cmaes")
plan = planners.make_plan("cmaes")
