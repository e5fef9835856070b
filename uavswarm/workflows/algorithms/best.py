"""algo=best: the best planner, CMA-ES (``algo=cmaes``'s settings, rule by rule) started from the
best of the formation-keeping plan, the exact grid optimum and the pile-ups, and under rule 2
the rendezvous plans, and under rules 2-3 the chain plans (``uavswarm.planners.seeds``), so that
scene by scene its plan is never below any of them: the ``best`` row of evaluate.py. Under rules
2-3 the polish starts from the four best seed candidates, with a short step.

The rendezvous seed is rule 2's alone: rule 1's grid optimum is already a pile-up, and rule 3
forbids any meeting (measured with it: +1 % F at twice the time, docs/planners.md).

Under rule 1 its search is a CMA-ES of 500 evaluations (a quarter of algo=cmaes's, no GA warm
start): the grid seed and its polish are within 5 % of the best known plan on every test scene,
and within twice the GA's time.

Under rules 2-3 it plans every scene four times over (``runs``), each run with four times
algo=cmaes's CMA-ES budget, and each scene keeps its best run: independent runs find other optima
of this rugged landscape, where one longer run stalls on its first (docs/planners.md, with the
trade-off of time against the share of scenes within 5 % of the best known plan)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from uavswarm.planners.optimize import HybridConfig
from uavswarm.planners.seeds import check_seeds
from uavswarm.workflows import planners
from uavswarm.workflows.algorithms import cmaes


def _by_rule_defaults() -> dict:
    table = cmaes.by_rule_defaults()
    # rule 1: a CMA-ES of 500 evaluations, no GA warm start (algo=cmaes: 550 GA evaluations, then
    # 2,000 of CMA-ES). The grid seed (a pile-up) and its polish do the work: on the test scenes
    # the whole budget scores as this one (standard 0.997 of the best known plan, released 1.000;
    # 100 % of scenes within 5 % each way), and this one takes 1.2x / 0.9x the GA's time
    # against 2.5x / 2.8x. On the held-out sets the mean F is within 0.3 % of the whole budget's
    # (near, drawn), and 1.0 % below it (beyond, where the search finds off-grid plans)
    table["rule1"] = {"ga_generations": 0, "budget": 500}
    # rules 2-3: four runs, each with four times algo=cmaes's CMA-ES evaluations (rule 2: its 300
    # GA evaluations, then 3,600 of CMA-ES); rule 1's one run of algo=cmaes's budget already
    # is within 5 % of its best known plan on every test scene (docs/planners.md, "Independent runs")
    table["rule2"] = {**table["rule2"], "seeds": ("grid", "pileup", "rendezvous"), "budget": 3900, "runs": 4}
    table["rule3"] = {**table["rule3"], "budget": 2000, "runs": 4}
    # rules 2-3: the chain seed too, and the polish from the four best seeds with a short step
    # (its candidates are at the rule's limit: a step of the default 0.05 of the cell, 3 m, breaks them)
    table["rule2"]["seeds"] += ("chain",)
    table["rule2"].update(seed_starts=4, seed_sigma=0.003)
    table["rule3"].update(seeds=("grid", "pileup", "chain"), seed_starts=4, seed_sigma=0.01)
    return table


@dataclass(frozen=True)
class Params(cmaes.Params):
    """``algo=cmaes``'s settings, the plans it starts from (``seeds``, names of
    ``uavswarm.planners.seeds.SEEDS``; the formation-keeping plan is always one) and how many
    independent runs each scene keeps the best of (``runs``, ``HybridConfig.runs``)."""

    task: str = "dataset"  # it plans one-epoch continuous finals: no scenario runs
    kind: str = "continuous"
    seeds: tuple = ("grid", "pileup")
    runs: int = 1
    #: the polish from the seeds: its CMA-ES evaluations, how many of the best seed candidates it
    #: starts from, and its initial step (``HybridConfig.seed_polish``, ``seed_starts``, ``seed_sigma``)
    seed_polish: int = 500
    seed_starts: int = 1
    seed_sigma: float = 0.05
    by_rule: dict = field(default_factory=_by_rule_defaults)

    def __post_init__(self) -> None:
        object.__setattr__(self, "seeds", check_seeds(self.seeds))
        if isinstance(self.by_rule, dict):  # a rule's seeds as a tuple too (YAML gives a list)
            table = {k: dict(v) if isinstance(v, dict) else v for k, v in self.by_rule.items()}
            for key, changes in table.items():
                if isinstance(changes, dict) and "seeds" in changes:
                    try:
                        changes["seeds"] = check_seeds(changes["seeds"])
                    except ValueError as e:
                        raise ValueError(f"by_rule.{key}.seeds: {e}") from None
            object.__setattr__(self, "by_rule", table)
        cmaes.Params.__post_init__(self)
        # runs (every rule's: cmaes.Params checks each rule's settings as one without a table, so
        # this runs for each)
        if not self.by_rule:
            HybridConfig(
                runs=self.runs, seed_polish=self.seed_polish, seed_starts=self.seed_starts, seed_sigma=self.seed_sigma
            )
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
        p = self.for_rule(rule)
        return dataclasses.replace(
            cfg,
            seeds=p.seeds,
            runs=p.runs,
            seed_polish=p.seed_polish,
            seed_starts=p.seed_starts,
            seed_sigma=p.seed_sigma,
        )


train = planners.train
plan = planners.make_plan("best")
