"""algo=mappo: every UAV an agent, one shared actor,
a critic that reads the global state too (see :mod:`~uavswarm.workflows.algorithms.marl`)."""

from __future__ import annotations

from dataclasses import dataclass

from uavswarm.workflows.algorithms import marl

NAME = "mappo"


@dataclass
class Params(marl.MarlParams):
    """MAPPO's settings (:class:`~uavswarm.workflows.algorithms.marl.MarlParams`)."""


def train(run, run_dir: str, log) -> dict:
    return marl.train(NAME, run, run_dir, log)


def plan_problem(run, prob):
    return marl.plan_problem(NAME, run, prob)


def plan(ctx) -> dict:
    return marl.plan(NAME, ctx)
