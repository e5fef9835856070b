"""uavswarm.planners.seeds: plans a search starts from, so that it never ends below them.

A continuous planner of one-epoch finals (``progressing``) starts from the formation-keeping plan.
``HybridConfig.seeds`` names more plans from :data:`SEEDS`. The search runs as without them; then
every seed is scored as the search scores its candidates (within the speed limit's reach,
through the repair where the planner has one), and on each scene where the best seed ranks
above the search's plan a short CMA-ES starts from it (``HybridConfig.seed_polish``). CMA-ES
scores its initial mean, so the plan returned is at least the best seed (feasibility first,
then fitness):

- ``grid``: the exact optimum with the finals on the target cell's grid
  (:func:`uavswarm.planners.exhaustive.exhaustive_discrete`; where that search applies: one static
  jammer, pattern antennas, the plane, at most ``MAX_PLANS`` plans; elsewhere it refuses by name);
- ``pileup``: every UAV at one grid point of the target cell, each of the K points a candidate
  (under rule 1 the grid optimum is such a pile-up; under rules 2-3 the repair spreads it into the
  tightest legal cluster around the point).

A seed is a function ``(problem, dtype, device) -> finals [S, M, N, D]`` (M candidates per scene).
"""

from __future__ import annotations

from collections.abc import Callable

import torch

from uavswarm.problems.epoch import EpochProblem

__all__ = ["SEEDS", "seed_plans", "check_seeds"]


def _grid(problem: EpochProblem, dtype, device) -> torch.Tensor:
    from uavswarm.planners.exhaustive import exhaustive_discrete

    return exhaustive_discrete(problem, dtype=dtype).finals.to(device, dtype).unsqueeze(1)


def _pileup(problem: EpochProblem, dtype, device) -> torch.Tensor:
    if problem.geometry.dims != 2:
        raise ValueError("the pileup seed puts the UAVs on the target cell's grid, a plane: 3-D plans have no pileup")
    grid = problem.target_cell.grid(problem.geometry.grid_n, dtype=dtype, device=device)  # [K, 2]
    s, n = problem.n_scenarios, problem.n_uavs
    return grid.view(1, -1, 1, 2).expand(s, -1, n, 2).contiguous()


#: seed name -> its plans
SEEDS: dict[str, Callable] = {"grid": _grid, "pileup": _pileup}


def check_seeds(names) -> tuple[str, ...]:
    """The seed names as a tuple, each a key of :data:`SEEDS`, none twice; else ``ValueError``."""
    if isinstance(names, str) or not isinstance(names, (list, tuple)):
        raise ValueError(f"seeds must be a list of names from {list(SEEDS)}, got {names!r}")
    bad = [x for x in names if x not in SEEDS]
    if bad:
        raise ValueError(f"unknown seed(s) {bad}; expected some of {list(SEEDS)}")
    if len(set(names)) != len(names):
        raise ValueError(f"seeds names one twice: {list(names)}")
    return tuple(names)


def seed_plans(problem: EpochProblem, names, dtype, device) -> torch.Tensor:
    """Every named seed's candidate finals, [S, M, N, D] (M: all of their candidates)."""
    return torch.cat([SEEDS[name](problem, dtype, device) for name in check_seeds(names)], dim=1)
