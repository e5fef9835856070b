"""Choose algo=knn_cont's k per collision rule by 5-fold cross-validation on its drawn training scenes.

    python scripts/knn_cv.py                      # rules 1-3, k in 1 2 3 5 8
    python scripts/knn_cv.py --rules 2 --ks 2 5

For each rule the drawn data set of ``algo=knn_cont`` (the paper's world, CMA-ES-taught; built first
when missing) is split into 5 folds. For each fold and k, the KNN (standardised features, distance
weights) is fitted on the other four and plans the fold's scenes as the table's row does: clipped to
the target cell and the reach, through the collision repair under rules 2-3, and decoded by
``+meet`` under rules 1-2. The score is the plans' mean F over the teacher's plans' mean F on the
same scenes. It prints, per rule and k, the mean over the folds, the best k (the largest mean),
and a JSON line last; ``uavswarm.workflows.algorithms.knn_cont.K_CROSS_VALIDATED`` holds its
choice. The test scenes are never used.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)


def cross_validate(run, rule: int, ks, folds: int = 5) -> dict[int, list[float]]:
    import torch
    from sklearn.neighbors import KNeighborsRegressor
    from sklearn.preprocessing import StandardScaler

    from uavswarm.problems.epoch import repair_plan, score_finals
    from uavswarm.workflows import artifacts
    from uavswarm.workflows.evaluation import Plan
    from uavswarm.workflows.learners import drawn_world, met, world_training_set

    data = world_training_set(run, rule, print, drawn_world(run, "knn_cont"))
    template, _ = artifacts.test_set(run, rule, lambda *a, **k: None).to_problem(run.dtype)  # radio, geometry
    x, y = np.asarray(data.features, np.float64), np.asarray(data.targets, np.float64)
    n = template.n_uavs
    names = data.meta["feature_names"]
    jx, jy = names.index("jammer1_x"), names.index("jammer1_y")
    s0 = names.index("start1_x")
    perm = np.random.default_rng(run.seed).permutation(len(x))

    def problem(idx):
        starts = torch.as_tensor(x[idx, s0 : s0 + 2 * n], dtype=run.dtype).view(-1, n, 2)
        jammer = torch.as_tensor(x[idx][:, [jx, jy]], dtype=run.dtype)
        return dataclasses.replace(template, starts=starts, jammer=jammer)

    def mean_f(p, finals) -> float:
        sc = score_finals(p, finals)
        return float(torch.where(sc.feasible, sc.fitness, torch.zeros_like(sc.fitness)).double().mean())

    out: dict[int, list[float]] = {k: [] for k in ks}
    for val in np.array_split(perm, folds):
        train = np.setdiff1d(perm, val)
        p = problem(val)
        teacher = mean_f(p, torch.as_tensor(y[val], dtype=run.dtype).view(-1, n, 2))
        scale = StandardScaler().fit(x[train])
        for k in ks:
            knn = KNeighborsRegressor(n_neighbors=k, weights="distance").fit(scale.transform(x[train]), y[train])
            f = torch.as_tensor(knn.predict(scale.transform(x[val])), dtype=run.dtype).view(-1, n, 2)
            f = p.within_reach(p.target_cell.clip(f))
            if rule > 1:
                f = repair_plan(p, f)
            if rule < 3:
                f = met(run, rule, p, Plan(f, 0.0)).finals
            out[k].append(mean_f(p, f) / teacher)
    return out


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rules", nargs="+", type=int, default=[1, 2, 3])
    ap.add_argument("--ks", nargs="+", type=int, default=[1, 2, 3, 5, 8])
    ap.add_argument("overrides", nargs="*", help="Hydra overrides, as evaluate.py takes them")
    args = ap.parse_args(argv)
    sys.path.insert(0, os.path.join(ROOT, "benchmarks"))
    from meet import _run  # the benchmarks' one way to compose a configuration

    from uavswarm import set_threads

    set_threads(os.cpu_count())
    run = _run(["algo=knn_cont", *args.overrides])
    print("| rule | " + " | ".join(f"k = {k}" for k in args.ks) + " | best |")
    print("|---:|" + "---:|" * (len(args.ks) + 1))
    result = {}
    for rule in args.rules:
        scores = {k: float(np.mean(v)) for k, v in cross_validate(run, rule, args.ks).items()}
        best = max(scores, key=scores.get)
        result[rule] = {"scores": scores, "best": best}
        print(f"| {rule} | " + " | ".join(f"{scores[k]:.3f}" for k in args.ks) + f" | {best} |", flush=True)
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
