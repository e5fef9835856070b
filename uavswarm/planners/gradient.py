"""uavswarm.planners.gradient: planning by gradient ascent through the radio kernel.

The kernel is differentiable (out of place when autograd records it; see
``antenna.needs_grad``), so the epoch fitness of a plan can be climbed directly: for one-epoch
problems (finals as the variables, the linear blend over the timeslots, nulls at the jammer),
:func:`gradient_plan` runs projected Adam on

    J(finals) = log10 F_epoch(finals) - penalty * sum over pairs of shortfall^2   [per m^2]

from several starts at once (``[S, K, N, 2]``), where the shortfall of a pair is how far it
falls below the minimum separation (x 1.001) in the rule's scope: the finals' distance (rule 2)
or the continuous closest approach over the start-final segment (rule 3; exact for linear
blends). The penalty weight grows geometrically during the run (an exterior penalty method), so
the search may cross infeasible regions early and ends feasible. After every step the finals are
projected onto the target cell (clipped: the projection onto a box). The last iterate of every
start is then scored exactly (the one scorer, the rule's collision check) together with the
seed plan, and the best by the feasibility-first key is returned: the result is never worse
than the seed (the formation-keeping plan when none is given).

What passes no gradient: the routed-link mask (piecewise constant: which links count changes
only where two paths tie), the clamp of distances at the floor, the minimum over links of C_min
(its gradient is that of the current minimum). The fitness is heavy-tailed, hence log10.

Used alone (random starts plus the formation-keeping plan) or as a polish after the GA or
CMA-ES (``seed=`` their best plan: a memetic hybrid; ``solvers.progressing(..., polish=cfg)``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import torch

from uavswarm._checks import require_ints
from uavswarm.physics.geometry import interpolate, keep_formation
from uavswarm.physics.radio import link_metrics
from uavswarm.planners.solution import EpochSolution, make_solution
from uavswarm.problems.epoch import EpochProblem, score_finals

__all__ = ["GradientConfig", "gradient_plan", "plan_objective"]


@dataclass(frozen=True)
class GradientConfig:
    """``starts``: random starts per scenario (the seed plan is always one more); ``steps``: Adam
    steps; ``lr``: Adam's step in metres; ``penalty``: the initial weight of the squared
    shortfall, multiplied by ``penalty_growth`` over the run (geometrically)."""

    starts: int = 8
    steps: int = 100
    lr: float = 1.0
    penalty: float = 0.01
    penalty_growth: float = 1e4

    def __post_init__(self) -> None:
        require_ints(self, ("starts",), 0)
        require_ints(self, ("steps",), 1)
        for key in ("lr", "penalty", "penalty_growth"):
            v = getattr(self, key)
            if not (isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0):
                raise ValueError(f"{key} must be a number > 0, got {v!r}")


def _shortfall(problem: EpochProblem, starts: torch.Tensor, finals: torch.Tensor) -> torch.Tensor:
    """Sum over pairs of the squared shortfall below the separation [S, K] (differentiable)."""
    if problem.rule == 1:
        return torch.zeros(finals.shape[:-2], dtype=finals.dtype, device=finals.device)
    sep = problem.radio.min_separation_m * 1.001
    n = finals.shape[-2]
    total = 0.0
    for i in range(n):
        for j in range(i + 1, n):
            r1 = finals[..., j, :] - finals[..., i, :]
            if problem.rule == 2:
                d = torch.sqrt((r1 * r1).sum(-1) + 1e-12)
            else:  # closest approach of the pair over the epoch (linear blend: one segment)
                r0 = (starts[..., j, :] - starts[..., i, :]).expand_as(r1)
                v = r1 - r0
                vv = (v * v).sum(-1).clamp_min(1e-12)
                s = (-(r0 * v).sum(-1) / vv).clamp(0.0, 1.0)
                e = r0 + s.unsqueeze(-1) * v
                d = torch.sqrt((e * e).sum(-1) + 1e-12)
            total = total + torch.relu(sep - d) ** 2
    return total


def plan_objective(problem: EpochProblem, finals: torch.Tensor, penalty: float) -> torch.Tensor:
    """J [S, K] of finals [S, K, N, 2] (see the module docstring)."""
    starts = problem.starts.to(finals.dtype).unsqueeze(1)
    traj = interpolate(starts, finals, problem.geometry.timeslots)  # [S, K, T, N, 2]
    if problem.jammer_power is not None and problem.jammer_power.reactive:
        raise ValueError(
            f"the gradient planner: a reactive power schedule ({problem.jammer_power.name!r}) switches on "
            "thresholds of the plan's C_min and has no gradient; use algo=cmaes or algo=ga"
        )
    m = link_metrics(
        traj,
        "strongest",
        problem.jammers_at(traj),
        problem.radio,
        problem.links,
        multi_jammer=True,
        validate=False,
        keep_links=False,
        jammer_power_db=problem.powers(traj.shape[2], traj.dtype, traj.device),
    )
    fit = m.fitness.mean(-1)
    return torch.log10(fit.clamp_min(1e-30)) - penalty * _shortfall(problem, starts, finals)


def gradient_plan(
    problem: EpochProblem,
    cfg: GradientConfig = GradientConfig(),
    *,
    generator: torch.Generator,
    seed: torch.Tensor | None = None,
    dtype=torch.float32,
):
    """Finals [S, N, 2] by multi-start projected Adam, with their exact score and the counts of
    work. ``seed``: a plan [S, N, 2] (e.g. the GA's) to start one run from and to never fall
    below; default: the formation-keeping plan. Returns an ``EpochSolution``."""

    t0 = time.perf_counter()
    device = generator.device
    s, n = problem.n_scenarios, problem.n_uavs
    cell = problem.target_cell
    starts = problem.starts.to(device, dtype)
    if seed is None:
        seed = keep_formation(starts, cell, problem.geometry.corridor_shift_m)
    seed = problem.within_reach(cell.clip(seed.to(device, dtype)))
    rand = cell.sample(s, cfg.starts, n, generator=generator, dtype=dtype, device=device)
    x = torch.cat([seed.unsqueeze(1), rand], dim=1).detach().requires_grad_()  # [S, K, N, 2]
    opt = torch.optim.Adam([x], lr=cfg.lr)
    lo, hi = cell.bounds(dtype, device)
    growth = cfg.penalty_growth ** (1.0 / max(1, cfg.steps - 1))
    penalty = cfg.penalty
    for _ in range(cfg.steps):
        opt.zero_grad(set_to_none=True)
        j = plan_objective(problem, x, penalty)
        (-j.sum()).backward()
        opt.step()
        with torch.no_grad():
            x.copy_(torch.maximum(torch.minimum(x, hi), lo))
            x.copy_(problem.within_reach(torch.nan_to_num(x, nan=float(lo[0]))))
        penalty *= growth
    with torch.no_grad():
        cands = x.detach()
        sc = score_finals(problem, cands)
        key = sc.rank_key()
        seed_sc = score_finals(problem, seed)
        best = key.argmax(1)
        finals = cands[torch.arange(s, device=device), best]
        keep = seed_sc.rank_key() >= key.gather(1, best.unsqueeze(1)).squeeze(1)
        finals = torch.where(keep.view(-1, 1, 1), seed, finals)
    traj = interpolate(starts, finals, problem.geometry.timeslots)
    sol: EpochSolution = make_solution(problem, traj, "gradient", t0)
    sol.seconds = time.perf_counter() - t0
    return sol


def grad_evaluations(cfg: GradientConfig) -> int:
    """Kernel evaluations (forward and backward) per scenario of one run."""
    return (cfg.starts + 1) * cfg.steps


def plan_epoch(
    problem: EpochProblem, cfg: GradientConfig, *, generator: torch.Generator, discrete: bool = False, dtype
):
    """The planner table's entry (``optimize.plan_epoch``): :func:`gradient_plan`. It plans
    continuous finals: ``discrete=True`` raises ``ValueError``."""
    if discrete:
        raise ValueError("the gradient planner plans continuous finals: it cannot teach the discrete set")
    return gradient_plan(problem, cfg, generator=generator, dtype=dtype)
