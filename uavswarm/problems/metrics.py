"""uavswarm.problems.metrics: the paper's per-algorithm metrics (MODEL.md section 7) and their summaries.

:func:`plan_metrics` scores planned finals of one-epoch problems through the one scorer
(:func:`uavswarm.problems.epoch.score_finals`) and returns per-sample arrays and the summary the
comparison tables use: mean fitness, C_avg, C_min, collision %, time per decision and the mean
Euclidean distance (MED) to reference finals (the GA's), plus medians and 95 % bootstrap
confidence intervals of the mean (the fitness is heavy-tailed).
"""

from __future__ import annotations

import numpy as np
import torch

from uavswarm.problems.epoch import EpochProblem, score_finals, score_flown

__all__ = ["plan_metrics", "bootstrap_ci", "med"]


def med(finals: torch.Tensor, reference: torch.Tensor) -> torch.Tensor:
    """Mean Euclidean distance per sample between two plans' finals [S, N, 2] -> [S] (metres)."""
    return torch.linalg.vector_norm(finals - reference, dim=-1).mean(dim=-1)


def bootstrap_ci(x, n_boot: int = 2000, level: float = 0.95, seed: int = 0) -> tuple[float, float]:
    """Percentile bootstrap confidence interval of the mean."""
    x = np.asarray(x, dtype=np.float64)
    if x.size == 0:
        return (float("nan"), float("nan"))
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, x.size, size=(n_boot, x.size))].mean(axis=1)
    lo, hi = np.quantile(means, [(1 - level) / 2, (1 + level) / 2])
    return float(lo), float(hi)


def plan_metrics(
    problem: EpochProblem,
    finals: torch.Tensor,
    *,
    reference_finals: torch.Tensor | None = None,
    seconds: float | None = None,
    nulls: torch.Tensor | None = None,
    trajectory: torch.Tensor | None = None,
    best_known=None,
) -> dict:
    """Per-sample arrays and the summary of planned finals [S, N, 2] for the problems (scored in
    the problems' dtype; ``nulls`` [S, T, N] degrees, None: at the jammer). ``trajectory`` [S, T,
    N, D]: the positions flown per timeslot (a closed loop's, whose finals are its last ones),
    scored as flown (:func:`uavswarm.problems.epoch.score_flown`) instead of as the blend to the finals.
    ``best_known`` [S]: the best known fitness of each sample's scene (NaN: none), for the gap
    columns ``best_known_ratio`` (mean F / F_best) and ``within_5pct_best`` (% of samples with a
    feasible plan at least 0.95 F_best), over the samples whose scene has one (NaN if none has)."""
    if trajectory is not None:
        sc = score_flown(problem, trajectory.to(problem.starts.dtype), nulls=nulls)
    else:
        sc = score_finals(problem, finals.to(problem.starts.dtype), nulls=nulls)
    s = problem.n_scenarios
    out = {
        "fitness": sc.fitness.double().cpu().numpy(),
        "c_avg": sc.c_avg.double().cpu().numpy(),
        "c_min": sc.c_min.double().cpu().numpy(),
        "collision": (~sc.feasible).cpu().numpy(),
    }
    summary = {
        "fitness_mean": float(out["fitness"].mean()),
        "c_avg_mean": float(out["c_avg"].mean()),
        "c_min_mean": float(out["c_min"].mean()),
        "collision_pct": float(out["collision"].mean() * 100.0),
        "time_per_decision_s": float(seconds / s) if seconds is not None else float("nan"),
        "med_m": float("nan"),
        "fitness_median": float(np.median(out["fitness"])),
        # the fitness with every rule violation scored 0 (as the environment's reward does)
        "fitness_feasible_mean": float((out["fitness"] * ~out["collision"]).mean()),
        "log10_fitness_mean": float(np.log10(1.0 + out["fitness"]).mean()),
    }
    summary["fitness_ci_low"], summary["fitness_ci_high"] = bootstrap_ci(out["fitness"])
    summary["best_known_ratio"] = summary["within_5pct_best"] = float("nan")
    if best_known is not None:
        bk = np.asarray(best_known, dtype=np.float64)
        known = np.isfinite(bk) & (bk > 0)
        if known.any():
            summary["best_known_ratio"] = float((out["fitness"][known] / bk[known]).mean())
            feasible_f = (out["fitness"] * ~out["collision"])[known]
            summary["within_5pct_best"] = float((feasible_f >= 0.95 * bk[known]).mean() * 100.0)
    if reference_finals is not None:
        out["med"] = med(finals.to(reference_finals.dtype), reference_finals).double().cpu().numpy()
        summary["med_m"] = float(out["med"].mean())
    out["summary"] = summary
    return out
