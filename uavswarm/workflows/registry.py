"""uavswarm.workflows.registry: the one place where an algorithm or a scenario name becomes code.

Each entry maps a name to its parameter dataclass (what ``algo=<name>`` or ``scenario=<name>``
composes: Hydra takes every key and default from it, ``config.hydra_nodes``) and to the module
with its functions:

- an algorithm's module has ``train(run, run_dir, log) -> dict`` (``python train.py algo=<name>``)
  and ``plan(ctx) -> {row name: Plan}`` (its rows of ``python evaluate.py``'s table);
- a scenario's module has ``run(run, run_dir, log) -> dict`` (``python train.py algo=ga
  scenario=<name>``) and ``evaluate(run, log) -> dict`` (``python evaluate.py scenario=<name>``:
  the paper's comparison for the paper's scenarios, the world's own table for ``world``).

Adding an algorithm: one module with ``Params``, ``train`` and ``plan`` and one line below (no
yaml: its defaults are the dataclass's);
the line says whether it teaches the data sets (``teacher``) and is a row of the default table
(``default_row``), from which ``teacher=`` and ``eval.algorithms`` take their lists.
Unknown names raise, naming the known ones; nothing falls back to another entry.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass


@dataclass(frozen=True)
class Entry:
    name: str
    module: str  # the module that holds Params and the entry's functions
    label: str = ""  # how tables name it
    #: the scenarios an algorithm runs under (evaluation plans one-epoch progressing problems)
    scenarios: tuple[str, ...] = ("progressing",)
    #: whether a float64 run is possible (PPO's environment is float32 only)
    float64: bool = True
    #: an algorithm that plans any one-epoch problem (several or moving jammers, any N): its
    #: module has ``plan_problem(run, problem) -> Plan``, a row of the ``world`` scenario's table
    worlds: bool = False
    #: a planner that can teach the discrete training sets (``teacher=<name>``): its ``Params`` has
    #: ``planner_config(rule)``, a configuration of the planner table (``planners.optimize.PLANNER_KINDS``)
    teacher: bool = False
    #: a row of ``python evaluate.py``'s default table (``eval.algorithms``)
    default_row: bool = False
    #: a row of every world's default table too (beside ``default_row``'s that plan worlds), where
    #: trained: the agents, which fly worlds only
    world_row: bool = False
    #: the artefact that the entries of the same name build and read (the discrete data set, the
    #: drawn scenes, the ``best`` row's plans): under ``eval.jobs`` the first such unit of a rule
    #: builds it and the others wait for that unit, not for its build lock
    #: (:mod:`uavswarm.workflows.parallel`)
    shares: str = ""
    #: the rough wall time of its unit in seconds, only to order ``eval.jobs``' work costliest
    #: first: ``timing.csv`` of ``python evaluate.py radio=released``, rule 3, on 2 cores, what it
    #: builds included (the first unit of a ``shares`` group pays the shared artefact)
    cost: float = 1.0

    def load(self):
        return importlib.import_module(self.module)

    @property
    def params(self) -> type:
        return self.load().Params

    def function(self, name: str):
        return getattr(self.load(), name)


_PAPER_SCENARIOS = ("static_antenna", "static_formation", "progressing", "mission", "adaptive")
#: the paper's scenarios, and the world beyond it (uavswarm.problems.worlds; presets in conf/scenario/)
_ALL_SCENARIOS = _PAPER_SCENARIOS + ("world",)

_A, _S = "uavswarm.workflows.algorithms.", "uavswarm.workflows.scenarios."
#: the learners of the paper's discrete data sets (which plan worlds beyond it too), and those
#: fitted on drawn scenes: rows of the default table, each group sharing its training set
_DISCRETE = {"scenarios": ("progressing", "world"), "worlds": True, "default_row": True, "shares": "discrete"}
_DRAWN = {"default_row": True, "shares": "drawn"}
ALGORITHMS: dict[str, Entry] = {
    "ga": Entry("ga", _A + "ga", "GA", scenarios=_ALL_SCENARIOS, worlds=True, teacher=True, default_row=True, cost=2.5),
    "cmaes": Entry(
        "cmaes",
        _A + "cmaes",
        "CMA-ES",
        scenarios=_ALL_SCENARIOS,
        worlds=True,
        teacher=True,
        default_row=True,
        cost=1.6,
    ),
    "best": Entry("best", _A + "best", "best (CMA-ES + seeds)", default_row=True, shares="best", cost=43.5),
    "waypoints": Entry("waypoints", _A + "waypoints", "best + waypoints", default_row=True, shares="best", cost=25.3),
    "gradient": Entry("gradient", _A + "gradient", "gradient"),
    "exhaustive": Entry("exhaustive", _A + "exhaustive", "exhaustive (grid)", teacher=True, default_row=True, cost=1.4),
    "knn": Entry("knn", _A + "knn", "KNN", cost=168.9, **_DISCRETE),
    "rf": Entry("rf", _A + "rf", "RF", cost=95.3, **_DISCRETE),
    "xgb": Entry("xgb", _A + "xgb", "XGBoost", cost=62.8, **_DISCRETE),
    # the same learners fitted on drawn scenes of the paper's world, planned by the teacher
    "knn_cont": Entry("knn_cont", _A + "knn_cont", "KNN (drawn scenes)", cost=69.5, **_DRAWN),
    "rf_cont": Entry("rf_cont", _A + "rf_cont", "RF (drawn scenes)", cost=6.6, **_DRAWN),
    "xgb_cont": Entry("xgb_cont", _A + "xgb_cont", "XGBoost (drawn scenes)", cost=27.4, **_DRAWN),
    "ppo": Entry(
        "ppo",
        _A + "ppo",
        "PPO",
        scenarios=("progressing", "world"),
        float64=False,
        worlds=True,
        default_row=True,
        cost=54.7,
    ),
    # every UAV an agent: one shared actor, trained with the agents as rsl-rl's rows (worlds only)
    "mappo": Entry("mappo", _A + "mappo", "MAPPO", scenarios=("world",), float64=False, worlds=True, world_row=True),
    "ippo": Entry("ippo", _A + "ippo", "IPPO", scenarios=("world",), float64=False, worlds=True, world_row=True),
    "random": Entry("random", _A + "random_baseline", "random", worlds=True, default_row=True, cost=0.1),
    "null_to_jammer": Entry("null_to_jammer", _A + "null_to_jammer", "null_to_jammer", worlds=True),
}
#: the planners that can teach the discrete training sets, and the rows of the default table (in order)
TEACHERS: tuple[str, ...] = tuple(name for name, e in ALGORITHMS.items() if e.teacher)
DEFAULT_ROWS: tuple[str, ...] = tuple(name for name, e in ALGORITHMS.items() if e.default_row)
#: the rows a world's default table adds to those (``python evaluate.py scenario=<world>``)
WORLD_ROWS: tuple[str, ...] = tuple(name for name, e in ALGORITHMS.items() if e.world_row)

SCENARIOS: dict[str, Entry] = {name: Entry(name, _S + name) for name in _ALL_SCENARIOS}


def _get(table: dict[str, Entry], kind: str, name) -> Entry:
    try:
        return table[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown {kind} {name!r}; expected one of {list(table)}") from None


def algorithm(name: str) -> Entry:
    return _get(ALGORITHMS, "algorithm", name)


def scenario(name: str) -> Entry:
    return _get(SCENARIOS, "scenario", name)
