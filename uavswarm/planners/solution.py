"""uavswarm.planners.solution: what every one-epoch planner returns.

:class:`EpochSolution` holds S plans and their score; :func:`make_solution` scores a batch of
trajectories under its problem and wraps them, so every planner (GA, CMA-ES, gradient, exhaustive
search, the baselines) reports the same fields, scored the same way.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import torch

from uavswarm.planners.ga import GAResult
from uavswarm.problems.epoch import EpochProblem, Score, computed_nulls, score_trajectories

__all__ = ["EpochSolution", "make_solution"]


@dataclass
class EpochSolution:
    """One-epoch plans for S problems: finals [S, N, 2], trajectory [S, T, N, 2], nulls
    [S, T, N] (degrees), their score ([S] fields), the solver's name and wall time."""

    finals: torch.Tensor
    trajectory: torch.Tensor
    nulls: torch.Tensor
    score: Score
    algorithm: str
    seconds: float
    ga: GAResult | None = None


def make_solution(
    problem: EpochProblem, traj: torch.Tensor, algorithm: str, t0: float, nulls=None, ga: GAResult | None = None
) -> EpochSolution:
    """Score trajectories ``traj`` [S, T, N, 2] (with ``nulls`` [S, T, N] degrees, or the
    problem's computed nulls when None) and wrap them; ``t0`` is the planner's
    ``time.perf_counter()`` at its start, so ``seconds`` is its wall time."""
    sc = score_trajectories(problem, traj.unsqueeze(1), nulls=None if nulls is None else nulls.unsqueeze(1))
    sc = Score(*(x.squeeze(1) for x in (sc.fitness, sc.c_avg, sc.c_min, sc.feasible, sc.violation)))
    if nulls is None:
        nulls = computed_nulls(problem, traj)
    return EpochSolution(traj[:, -1], traj, nulls, sc, algorithm, time.perf_counter() - t0, ga)
