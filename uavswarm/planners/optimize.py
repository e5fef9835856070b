"""uavswarm.planners.optimize: the one entry to the population optimisers over ``[S, P, G]`` genes.

``optimize(evaluate, space, cfg, S, generator=..., seed=plan)`` runs the GA for a
:class:`~uavswarm.planners.ga.GAConfig` and CMA-ES for a :class:`~uavswarm.planners.cmaes.CMAESConfig` (the
configuration's type picks the optimiser, in the one table ``OPTIMIZERS``), with the same
feasibility-first ranking, explicit generator and per-generation history. ``seed``: a plan
[S, G] the search starts from (the GA puts it into its random initial population, CMA-ES takes
it as its initial mean). Every scenario solver in :mod:`uavswarm.planners.scenarios` calls this.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import torch

from uavswarm.planners.cmaes import CMAESConfig, cmaes
from uavswarm.planners.exhaustive import ExhaustiveConfig
from uavswarm.planners.ga import GAConfig, GAResult, GeneSpace, evolve
from uavswarm.planners.gradient import GradientConfig
from uavswarm.problems.epoch import Score

__all__ = ["optimize", "OPTIMIZERS", "optimizer_name", "HybridConfig", "planner_to_dict", "planner_from_dict"]


@dataclass(frozen=True)
class HybridConfig:
    """Stages run one after the other, each starting from the best plan so far: e.g. a short GA
    for a global view, then CMA-ES from its best for the local climb, at the budget of the two
    together. ``polish``: gradient ascent through the kernel from the final best (one-epoch
    finals problems, :func:`uavswarm.planners.scenarios.progressing`): the memetic hybrid.

    ``repair``: constraint handling by repair (rules 2-3, continuous one-epoch finals, in the
    plane or 3-D): every candidate is scored as the plan the safety layer makes of it
    (``scenarios.repair_plan`` with ``repair`` push-apart rounds and no fallback; the genes stay
    as they are, a Baldwinian repair) and the plan returned is the repaired best. 0: off. Rule 1,
    finals on the discrete grid (a repair would move them off it) and per-timeslot genes have no
    repair: their candidates are scored as they are.

    ``budget_genes``: the CMA-ES stages' budgets are set for a search over this many genes; a
    search over G genes gets ``round(budget * G / budget_genes)`` evaluations per stage (8 UAVs'
    finals, 16 genes, twice the 4 UAVs' 8; altitude genes too). 0: the budgets as given."""

    stages: tuple = (GAConfig(generations=25), CMAESConfig(budget=1250, sigma0=0.05, restarts="none"))
    polish: GradientConfig | None = None
    repair: int = 0
    budget_genes: int = 0

    def __post_init__(self) -> None:
        if not self.stages:
            raise ValueError("HybridConfig needs at least one stage")
        if isinstance(self.repair, bool) or not isinstance(self.repair, int) or self.repair < 0:
            raise ValueError(
                f"HybridConfig.repair must be an int >= 0 (push-apart rounds; 0: off), got {self.repair!r}"
            )
        if isinstance(self.budget_genes, bool) or not isinstance(self.budget_genes, int) or self.budget_genes < 0:
            raise ValueError(
                "HybridConfig.budget_genes must be an int >= 0 (the gene count the CMA-ES budgets are "
                f"set for; 0: as given), got {self.budget_genes!r}"
            )
        for st in self.stages:
            _entry(st)  # a known optimiser
            if isinstance(st, HybridConfig):
                raise ValueError("HybridConfig stages are single optimisers")

    @property
    def budget(self) -> int:
        return sum(_budget(st) for st in self.stages)


def _budget(cfg) -> int:
    return cfg.population * (cfg.generations + 1) if isinstance(cfg, GAConfig) else cfg.budget


def _ga(evaluate, space, cfg: GAConfig, s, *, generator, dtype, device, seed, progress) -> GAResult:
    init = None
    if seed is not None:
        init = space.sample((s, cfg.population), generator, dtype, device)
        init[:, 0] = seed.to(device, dtype)
    return evolve(
        evaluate, space, cfg, s, generator=generator, dtype=dtype, device=device, init=init, progress=progress
    )


def _cmaes(evaluate, space, cfg: CMAESConfig, s, *, generator, dtype, device, seed, progress) -> GAResult:
    return cmaes(evaluate, space, cfg, s, generator=generator, dtype=dtype, device=device, init=seed, progress=progress)


def _hybrid(evaluate, space, cfg: HybridConfig, s, *, generator, dtype, device, seed, progress) -> GAResult:
    results = []
    for st in cfg.stages:
        st = scaled_stage(st, cfg.budget_genes, int(space.low.shape[-1]))
        res = _entry(st)[1](
            evaluate, space, st, s, generator=generator, dtype=dtype, device=device, seed=seed, progress=progress
        )
        results.append(res)
        seed = res.best_genes
    best = results[-1]  # every stage starts from the previous best and keeps its best-so-far
    history = {k: torch.cat([r.history[k] for r in results]) for k in best.history}
    return GAResult(
        best.best_genes,
        best.score,
        history,
        sum(r.generations_run for r in results),
        sum(r.evaluations for r in results),
        population=best.population,
        extras={"stages": [optimizer_name(st) for st in cfg.stages]},
    )


def scaled_stage(st, budget_genes: int, genes: int):
    """A hybrid's stage for a search over ``genes`` genes: a CMA-ES stage's budget scaled by
    genes / budget_genes (``HybridConfig.budget_genes``; 0: unchanged); other stages as they are."""
    if not budget_genes or not isinstance(st, CMAESConfig) or genes == budget_genes:
        return st
    return dataclasses.replace(st, budget=max(1, round(st.budget * genes / budget_genes)))


#: configuration type -> (name, optimiser)
OPTIMIZERS = {GAConfig: ("ga", _ga), CMAESConfig: ("cmaes", _cmaes), HybridConfig: ("hybrid", _hybrid)}


def _entry(cfg):
    for cls, entry in OPTIMIZERS.items():
        if type(cfg) is cls or isinstance(cfg, cls):
            return entry
    raise TypeError(f"no optimiser for a {type(cfg).__name__}; expected one of {[c.__name__ for c in OPTIMIZERS]}")


def optimizer_name(cfg) -> str:
    return _entry(cfg)[0]


def optimize(
    evaluate: Callable[[torch.Tensor], Score],
    space: GeneSpace,
    cfg,
    n_scenarios: int,
    *,
    generator: torch.Generator,
    dtype=torch.float32,
    device=None,
    seed: torch.Tensor | None = None,
    progress=None,
) -> GAResult:
    device = torch.device(device) if device is not None else generator.device
    return _entry(cfg)[1](
        evaluate, space, cfg, n_scenarios, generator=generator, dtype=dtype, device=device, seed=seed, progress=progress
    )


#: planners that plan whole problems rather than optimise genes through an evaluate callback
_PLAN_ONLY = {GradientConfig: "gradient", ExhaustiveConfig: "exhaustive"}


def planner_to_dict(cfg) -> dict:
    """A JSON-able dict of a planner configuration (an optimiser's, the gradient planner's or the exhaustive search's),
    with its kind; the inverse of :func:`planner_from_dict`."""
    if isinstance(cfg, HybridConfig):
        d = {
            "kind": "hybrid",
            "stages": [planner_to_dict(st) for st in cfg.stages],
            "polish": None if cfg.polish is None else dataclasses.asdict(cfg.polish),
        }
        if cfg.repair:  # only when on: the data sets taught without it keep their fingerprints
            d["repair"] = cfg.repair
        if cfg.budget_genes:  # likewise
            d["budget_genes"] = cfg.budget_genes
        return d
    for cls, kind in _PLAN_ONLY.items():
        if isinstance(cfg, cls):
            return {"kind": kind, **dataclasses.asdict(cfg)}
    return {"kind": optimizer_name(cfg), **dataclasses.asdict(cfg)}


def planner_from_dict(d: dict):
    d = dict(d)
    kind = d.pop("kind", None)
    if kind == "hybrid":
        return HybridConfig(
            stages=tuple(planner_from_dict(st) for st in d["stages"]),
            polish=None if d.get("polish") is None else GradientConfig(**d["polish"]),
            repair=d.get("repair", 0),
            budget_genes=d.get("budget_genes", 0),
        )
    for cls, name in _PLAN_ONLY.items():
        if name == kind:
            return cls(**d)
    for cls, (name, _) in OPTIMIZERS.items():
        if name == kind:
            return cls(**d)
    kinds = [n for n, _ in OPTIMIZERS.values()] + list(_PLAN_ONLY.values())
    raise ValueError(f"unknown planner kind {kind!r}; expected one of {kinds}")
