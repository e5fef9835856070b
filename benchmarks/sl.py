"""Supervised learners: fit time on the full discrete GA data set and inference decisions per second.

    python benchmarks/sl.py                   # rule 2; generates the 305,760-row set first if missing
    python benchmarks/sl.py --quick           # the shipped small set (10,920 rows), CI smoke run

The full data set is cached at ``artifacts/datasets/discrete_rule{R}_standard.npz`` (where ``train.py`` puts it)
(generation is
resumable). Each learner is fitted once; inference is timed on the continuous GA test set
(2,400 rows: the authors' 100 inputs x 24 orderings), where the paper's metrics are also
reported with and without the collision repair. Prints a table, then one JSON line.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time

import torch

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from uavswarm import set_threads  # noqa: E402
from uavswarm.learning import datasets as ds  # noqa: E402
from uavswarm.learning.sl import LEARNERS, SLConfig, SwarmRegressor, evaluate_learner  # noqa: E402
from uavswarm.workflows import artifacts  # noqa: E402
from uavswarm.workflows.artifacts import shipped_dataset  # noqa: E402
from uavswarm.workflows.config import RunConfig  # noqa: E402


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rule", type=int, default=2, choices=[1, 2, 3])
    ap.add_argument("--quick", action="store_true", help="train on the shipped small set")
    ap.add_argument("--data", default=None, help="discrete data set (.npz); generated if missing")
    ap.add_argument("--test", default=None, help="continuous test set (.npz); default: the shipped one")
    ap.add_argument("--learners", default=",".join(LEARNERS))
    ap.add_argument("--device", default="cpu", choices=["cpu", "cuda"])
    ap.add_argument("--threads", default="auto", help="torch threads: auto (uavswarm.threads) or an int")
    args = ap.parse_args(argv)
    set_threads(args.threads)

    run = RunConfig(rule=args.rule, artifacts_dir=os.path.join(ROOT, "artifacts"))
    if args.quick:
        train_path = shipped_dataset("discrete", args.rule, small=True)
    else:
        spec = artifacts.dataset_spec(run, args.rule, "discrete")
        train_path = args.data or artifacts.dataset_path(run, spec)
        if not os.path.exists(train_path):
            print(f"generating the full discrete data set for rule {args.rule} into {train_path} ...", flush=True)
            ds.generate(spec, train_path)
    test_path = args.test or shipped_dataset("continuous", args.rule)
    train, test = ds.load(train_path), ds.load(test_path)
    machine = f"{platform.machine()}, {os.cpu_count()} cores, torch {torch.__version__}"
    print(
        f"uavswarm supervised learners: rule {args.rule}, train {len(train):,} rows ({os.path.basename(train_path)}), "
        f"test {len(test):,} rows; machine: {machine}"
    )
    print(
        f"{'learner':<8}{'fit s':>9}{'decisions/s':>14}{'fitness':>12}{'coll %':>8}{'MED m':>8}"
        f"{'fitness+repair':>16}{'coll %':>8}"
    )
    out = {"rule": args.rule, "train_rows": len(train), "test_rows": len(test), "machine": machine, "learners": {}}
    for name in args.learners.split(","):
        cfg = SLConfig(learner=name, device=args.device)
        t0 = time.perf_counter()
        model = SwarmRegressor(cfg).fit(train)
        fit_s = time.perf_counter() - t0
        raw = evaluate_learner(model, test)["summary"]
        fixed = evaluate_learner(model, test, repair=True)["summary"]
        t0 = time.perf_counter()
        model.predict(test.features)
        rate = len(test) / (time.perf_counter() - t0)
        out["learners"][name] = {
            "fit_s": fit_s,
            "decisions_per_s": rate,
            "fitness_mean": raw["fitness_mean"],
            "collision_pct": raw["collision_pct"],
            "med_m": raw["med_m"],
            "repaired_fitness_mean": fixed["fitness_mean"],
            "repaired_collision_pct": fixed["collision_pct"],
            "repaired_time_per_decision_s": fixed["time_per_decision_s"],
        }
        print(
            f"{name:<8}{fit_s:>9.1f}{rate:>14,.0f}{raw['fitness_mean']:>12.3e}{raw['collision_pct']:>8.1f}"
            f"{raw['med_m']:>8.1f}{fixed['fitness_mean']:>16.3e}{fixed['collision_pct']:>8.1f}"
        )
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
