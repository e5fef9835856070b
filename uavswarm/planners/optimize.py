"""uavswarm.planners.optimize: the one table of planners, and the one entry to the population optimisers.

:data:`PLANNER_KINDS` holds one :class:`PlannerKind` per planner configuration type (GA, CMA-ES, a
hybrid of stages, the gradient planner, the exhaustive search): its name (what a data set's spec
stores), its optimiser over ``[S, P, G]`` genes where it has one, and how it plans a one-epoch
problem. Everything that turns a planner configuration into code goes through it:
:func:`optimize`, :func:`plan_epoch`, :func:`planner_to_dict` / :func:`planner_from_dict`.

``optimize(evaluate, space, cfg, S, generator=..., seed=plan)`` runs the GA for a
:class:`~uavswarm.planners.ga.GAConfig` and CMA-ES for a :class:`~uavswarm.planners.cmaes.CMAESConfig`,
with the same feasibility-first ranking, explicit generator and per-generation history. ``seed``: a
plan [S, G] the search starts from (the GA puts it into its random initial population, CMA-ES takes
it as its initial mean). Every scenario solver in :mod:`uavswarm.planners.scenarios` calls this.
An unknown configuration type raises ``TypeError``, an unknown kind name ``ValueError``; nothing
falls back to another planner.
"""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Callable
from dataclasses import dataclass

import torch

from uavswarm.planners.cmaes import CMAESConfig, cmaes
from uavswarm.planners.exhaustive import ExhaustiveConfig
from uavswarm.planners.ga import GAConfig, GAResult, GeneSpace, evolve
from uavswarm.planners.gradient import GradientConfig
from uavswarm.planners.seeds import check_seeds
from uavswarm.problems.epoch import Score

__all__ = [
    "optimize",
    "PLANNER_KINDS",
    "PlannerKind",
    "planner_kind",
    "optimizer_name",
    "plan_epoch",
    "HybridConfig",
    "planner_to_dict",
    "planner_from_dict",
]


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

    ``seeds``: plans of :data:`uavswarm.planners.seeds.SEEDS` (the grid optimum, the pile-ups)
    scored after the search; on a scene where the best of them ranks above the search's plan, a
    CMA-ES of ``seed_polish`` evaluations starts from it, so the plan returned is never below any
    seed. One-epoch continuous finals only.

    ``budget_genes``: the CMA-ES stages' budgets are set for a search over this many genes; a
    search over G genes gets ``round(budget * G / budget_genes)`` evaluations per stage (8 UAVs'
    finals, 16 genes, twice the 4 UAVs' 8; altitude genes too). 0: the budgets as given.

    ``seed_starts``: the polish starts from the scene's best ``seed_starts`` seed candidates
    (feasibility first), each its own CMA-ES of ``seed_polish`` evaluations in one batch, and the
    scene keeps the best of them: a multi-start from the seeds (1: the best seed alone);
    ``seed_sigma`` its initial step size.

    ``runs``: the whole search (stages, seeds, polish) this many times over, each run with random
    streams of its own (one batch of ``runs`` x S problems), and each scene keeps its best run
    (feasibility first): a multi-start."""

    stages: tuple = (GAConfig(generations=25), CMAESConfig(budget=1250, sigma0=0.05, restarts="none"))
    polish: GradientConfig | None = None
    repair: int = 0
    budget_genes: int = 0
    #: plans the result must not fall below (names of ``uavswarm.planners.seeds.SEEDS``): scored
    #: after the search, and polished from where one beats it (one-epoch continuous finals)
    seeds: tuple = ()
    #: CMA-ES evaluations from the best seed on the scenes where it beats the search (0: the seed as it is)
    seed_polish: int = 500
    #: independent runs of the whole search, each scene keeping its best (1: one run)
    runs: int = 1
    #: how many of the best seed candidates the polish starts from, each its own CMA-ES of
    #: ``seed_polish`` evaluations (one batch), the scene keeping the best (1: the best seed only)
    seed_starts: int = 1
    #: the polish's initial step size (a fraction of the gene box's side, CMA-ES's ``sigma0``)
    seed_sigma: float = 0.05

    def __post_init__(self) -> None:
        object.__setattr__(self, "seeds", check_seeds(self.seeds))
        if isinstance(self.runs, bool) or not isinstance(self.runs, int) or self.runs < 1:
            raise ValueError(f"HybridConfig.runs must be an int >= 1 (independent runs), got {self.runs!r}")
        if isinstance(self.seed_polish, bool) or not isinstance(self.seed_polish, int) or self.seed_polish < 0:
            raise ValueError(f"HybridConfig.seed_polish must be an int >= 0 (evaluations), got {self.seed_polish!r}")
        if isinstance(self.seed_starts, bool) or not isinstance(self.seed_starts, int) or self.seed_starts < 1:
            raise ValueError(
                f"HybridConfig.seed_starts must be an int >= 1 (seed candidates polished), got {self.seed_starts!r}"
            )
        if (
            isinstance(self.seed_sigma, bool)
            or not isinstance(self.seed_sigma, (int, float))
            or not self.seed_sigma > 0
        ):
            raise ValueError(f"HybridConfig.seed_sigma must be a number > 0 (CMA-ES's sigma0), got {self.seed_sigma!r}")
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


def _hybrid_to_dict(cfg: HybridConfig) -> dict:
    d = {
        "stages": [planner_to_dict(st) for st in cfg.stages],
        "polish": None if cfg.polish is None else dataclasses.asdict(cfg.polish),
    }
    if cfg.repair:  # only when on: the data sets taught without it keep their fingerprints
        d["repair"] = cfg.repair
    if cfg.budget_genes:  # likewise
        d["budget_genes"] = cfg.budget_genes
    if cfg.seeds:  # likewise
        d["seeds"] = list(cfg.seeds)
        d["seed_polish"] = cfg.seed_polish
        if cfg.seed_starts != 1:  # likewise
            d["seed_starts"] = cfg.seed_starts
        if cfg.seed_sigma != 0.05:  # likewise
            d["seed_sigma"] = cfg.seed_sigma
    if cfg.runs != 1:  # likewise
        d["runs"] = cfg.runs
    return d


def _hybrid_from_dict(d: dict) -> HybridConfig:
    return HybridConfig(
        stages=tuple(planner_from_dict(st) for st in d["stages"]),
        polish=None if d.get("polish") is None else GradientConfig(**d["polish"]),
        repair=d.get("repair", 0),
        budget_genes=d.get("budget_genes", 0),
        seeds=tuple(d.get("seeds", ())),
        seed_polish=d.get("seed_polish", 500),
        seed_starts=d.get("seed_starts", 1),
        seed_sigma=d.get("seed_sigma", 0.05),
        runs=d.get("runs", 1),
    )


@dataclass(frozen=True)
class PlannerKind:
    """One planner configuration type. ``name``: what a data set's spec stores as its planner's
    ``kind``; ``config``: the configuration class; ``optimiser``: the population optimiser that
    :func:`optimize` runs for it (None: it plans whole problems, not genes through an evaluate
    callback); ``plan``: ``"module:function"`` planning a one-epoch problem,
    ``function(problem, cfg, *, generator, discrete, dtype) -> EpochSolution`` (named, not imported:
    the GA's lives with the scenarios above this module); ``to_dict`` / ``from_dict``: the
    configuration's fields (default: every dataclass field)."""

    name: str
    config: type
    optimiser: Callable | None
    plan: str
    to_dict: Callable | None = None
    from_dict: Callable | None = None

    def plan_function(self) -> Callable:
        module, _, function = self.plan.partition(":")
        return getattr(importlib.import_module(module), function)


_PROGRESSING = "uavswarm.planners.scenarios:progressing"
#: the one table of planners, in lookup order (a configuration is of the first kind it is an instance of)
PLANNER_KINDS: tuple[PlannerKind, ...] = (
    PlannerKind("ga", GAConfig, _ga, _PROGRESSING),
    PlannerKind("cmaes", CMAESConfig, _cmaes, _PROGRESSING),
    PlannerKind("hybrid", HybridConfig, _hybrid, _PROGRESSING, _hybrid_to_dict, _hybrid_from_dict),
    PlannerKind("gradient", GradientConfig, None, "uavswarm.planners.gradient:plan_epoch"),
    PlannerKind("exhaustive", ExhaustiveConfig, None, "uavswarm.planners.exhaustive:plan_epoch"),
)


def planner_kind(cfg) -> PlannerKind:
    """The kind of a planner configuration; another type raises ``TypeError`` naming the known ones."""
    for kind in PLANNER_KINDS:
        if type(cfg) is kind.config or isinstance(cfg, kind.config):
            return kind
    raise TypeError(
        f"no planner for a {type(cfg).__name__}; expected one of {[k.config.__name__ for k in PLANNER_KINDS]}"
    )


def _entry(cfg):
    """(name, optimiser) of a population optimiser's configuration."""
    optimisers = [k for k in PLANNER_KINDS if k.optimiser is not None]
    for kind in optimisers:
        if type(cfg) is kind.config or isinstance(cfg, kind.config):
            return kind.name, kind.optimiser
    raise TypeError(
        f"no optimiser for a {type(cfg).__name__}; expected one of {[k.config.__name__ for k in optimisers]}"
    )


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


def plan_epoch(problem, cfg, *, generator, discrete: bool = False, dtype=None):
    """Plan S one-epoch problems with any planner configuration (its kind's ``plan``): finals on
    the target grid with ``discrete`` (a planner of continuous finals only refuses it). Returns an
    :class:`~uavswarm.planners.solution.EpochSolution`."""
    dtype = problem.starts.dtype if dtype is None else dtype
    return planner_kind(cfg).plan_function()(problem, cfg, generator=generator, discrete=discrete, dtype=dtype)


def planner_to_dict(cfg) -> dict:
    """A JSON-able dict of a planner configuration, with its kind; the inverse of :func:`planner_from_dict`."""
    kind = planner_kind(cfg)
    return {"kind": kind.name, **(kind.to_dict(cfg) if kind.to_dict else dataclasses.asdict(cfg))}


def planner_from_dict(d: dict):
    """The planner configuration of :func:`planner_to_dict`'s dict; an unknown kind raises ``ValueError``."""
    d = dict(d)
    name = d.pop("kind", None)
    for kind in PLANNER_KINDS:
        if kind.name == name:
            return kind.from_dict(d) if kind.from_dict else kind.config(**d)
    raise ValueError(f"unknown planner kind {name!r}; expected one of {[k.name for k in PLANNER_KINDS]}")
