"""The best planner's seeds, one at a time: what each adds, and what it costs.

On the authors' 100 test scenes (one ordering each), under the standard and released presets
and rules 1-3, ``algo=best``'s planner (``algo=cmaes``'s settings for the rule) runs with the
seeds ``grid,pileup``, ``grid,pileup,rendezvous`` and ``grid,pileup,chain`` (``--seeds`` sets the
lists), and the rendezvous seed and the chain seed (its best candidate) alone are scored as the
search scores its candidates. Reported per case: mean F,
mean F / F_best and the share of scenes within 5 % of F_best (``assets/best_known.csv``, the
table of the configuration), and milliseconds per scene (batched over the 100 scenes). The
reference is the seed list without ``rendezvous``, in the same run. One command, a table, a JSON
line last:

    python benchmarks/seeds.py
    python benchmarks/seeds.py --presets released --rules 2
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import sys
import time

import numpy as np
import torch

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

from uavswarm import set_threads  # noqa: E402


def _problem(preset: str, rule: int):
    from hydra import compose, initialize_config_dir

    from uavswarm.planners.exhaustive import relabellings
    from uavswarm.problems.best_known import BestKnown, default_best_known_path, models_key
    from uavswarm.workflows import artifacts
    from uavswarm.workflows.config import from_hydra, register_configs

    register_configs()
    with initialize_config_dir(config_dir=os.path.join(ROOT, "conf"), version_base="1.3"):
        cfg = compose(config_name="config", overrides=[f"radio={preset}"])
    run = from_hydra(cfg, "evaluate")
    test = artifacts.test_set(run, rule, lambda *a, **k: None)
    prob, _ = test.to_problem(run.dtype)
    first, _, _ = relabellings(prob)
    scenes = prob.subset(first)
    best = BestKnown.load(default_best_known_path()).fitness(
        models_key(test.spec.world(), rule), scenes.starts, scenes.jammer
    )
    return run, scenes, best


def _row(name, fit, best, seconds, n) -> dict:
    ratio = fit / best
    return {
        "case": name,
        "F": float(fit.mean()),
        "x_best_known": float(np.nanmean(ratio)),
        "within_5pct": float(np.nanmean(ratio >= 0.95) * 100),
        "ms_per_scene": seconds / n * 1e3,
    }


def measure(preset: str, rule: int, seed_lists) -> list[dict]:
    from uavswarm.planners.scenarios import candidate_score, progressing
    from uavswarm.planners.seeds import chain, rendezvous

    run, scenes, best = _problem(preset, rule)
    planner = run.params_for("best").planner_config(rule)
    rows = []
    for seeds in seed_lists:
        cfg = dataclasses.replace(planner, seeds=seeds)
        t0 = time.perf_counter()
        sol = progressing(scenes, cfg, generator=torch.Generator().manual_seed(run.seed), dtype=run.dtype)
        dt = time.perf_counter() - t0
        fit = torch.where(sol.score.feasible, sol.score.fitness, torch.zeros_like(sol.score.fitness)).double().numpy()
        rows.append(_row("best, seeds " + "+".join(seeds), fit, best, dt, scenes.n_scenarios))

    score = candidate_score(planner.repair)

    t0 = time.perf_counter()
    plan = rendezvous(scenes, run.dtype, torch.device("cpu"), score)
    dt = time.perf_counter() - t0
    key = score(scenes, plan)[:, 0].double().numpy()
    rows.append(_row("the rendezvous seed alone", np.where(key > 0, key, 0.0), best, dt, scenes.n_scenarios))
    if rule > 1:  # rule 1: the grid optimum, a pile-up, is the chain of 1 mm gaps already
        t0 = time.perf_counter()
        plans = chain(scenes, run.dtype, torch.device("cpu"), score)
        dt = time.perf_counter() - t0
        key = score(scenes, plans[:, :1])[:, 0].double().numpy()
        rows.append(_row("the chain seed alone", np.where(key > 0, key, 0.0), best, dt, scenes.n_scenarios))
    return rows


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--presets", nargs="+", default=["standard", "released"])
    ap.add_argument("--rules", nargs="+", type=int, default=[1, 2, 3])
    ap.add_argument("--seeds", nargs="+", default=["grid,pileup", "grid,pileup,rendezvous", "grid,pileup,chain"])
    ap.add_argument("--threads", type=int, default=None)
    args = ap.parse_args(argv)
    set_threads(args.threads or os.cpu_count())
    seed_lists = [tuple(s.split(",")) for s in args.seeds]
    machine = f"{platform.machine()}, {os.cpu_count()} cores, torch {torch.__version__}"
    print(f"the best planner's seeds on the authors' 100 test scenes; machine: {machine}")
    print("| preset | rule | case | F | x best known | within 5 % | ms / scene |\n|---|---:|---|---:|---:|---:|---:|")
    out = []
    for preset in args.presets:
        for rule in args.rules:
            for r in measure(preset, rule, seed_lists):
                r = {"preset": preset, "rule": rule, **r}
                out.append(r)
                print(
                    f"| {preset} | {rule} | {r['case']} | {r['F']:.3g} | {r['x_best_known']:.3f} | "
                    f"{r['within_5pct']:.0f} % | {r['ms_per_scene']:.1f} |",
                    flush=True,
                )
    result = {"machine": machine, "rows": out}
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
