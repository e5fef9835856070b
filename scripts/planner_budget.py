"""The best planner's quality against its budget and its runs, written into docs/planners.md.

    python scripts/planner_budget.py                  # standard and released, rules 1-3, then the page
    python scripts/planner_budget.py --no-run         # write the page from results/planner_budget.json

For each preset and rule it plans the evaluation's test scenes (the authors' 100, each once, as
evaluate.py's planner rows plan them before giving each of a scene's 24 orderings its plan,
renumbered) with ``algo=best``'s rule settings (its seeds and repair) but ``algo=cmaes``'s CMA-ES
budgets scaled (``x``), and ``runs`` independent runs, with evaluate.py's threads. It reports the
wall time per scene (evaluate.py's ``s / decision``) and over the GA's on this machine (its test
set's time per run, one per scene, kept when the set was made here and timed again otherwise),
the mean ratio to the best known plan (``assets/best_known.csv``) and the share of scenes within
5 % of it; ``algo=best``'s own setting is marked. The table lands between the markers of
docs/planners.md with the command, the commit and the machine stamped in.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import docs_agents as da  # noqa: E402  (write_between)
import docs_results as dr  # noqa: E402  (stamps, number format)

ROOT = dr.ROOT
OUT = os.path.join(ROOT, "results")
JSON = os.path.join(OUT, "planner_budget.json")
PAGE = os.path.join(ROOT, "docs", "planners.md")
MARK = ("<!-- budget:start (scripts/planner_budget.py writes this part) -->", "<!-- budget:end -->")
PRESETS = {"standard": [], "released": ["radio=released"]}
#: (CMA-ES budget scale, runs): one run at growing budgets, then independent runs
VARIANTS = ((1, 1), (4, 1), (10, 1), (24, 1), (1, 4), (2, 4), (4, 4))


def _cmaes_budget(stages) -> int:
    """The CMA-ES evaluations of a planner's stages."""
    from uavswarm.planners.cmaes import CMAESConfig

    return sum(st.budget for st in stages if isinstance(st, CMAESConfig))


def measure(preset: str, overrides: list[str], rules) -> list[dict]:
    import torch

    from uavswarm import threads
    from uavswarm.learning.datasets import seconds_per_run
    from uavswarm.planners.cmaes import CMAESConfig
    from uavswarm.planners.exhaustive import relabellings
    from uavswarm.planners.optimize import HybridConfig, plan_epoch
    from uavswarm.problems.best_known import BestKnown, models_key
    from uavswarm.workflows import artifacts
    from uavswarm.workflows.envs import compose

    run = compose(*overrides, f"eval.rules=[{','.join(map(str, rules))}]")
    table = BestKnown.load()
    threads.set_threads(run.threads)  # as evaluate.py sets them (auto: the usable cores)
    rows = []
    for rule in run.eval.rules:
        test = artifacts.test_set(run, rule, print)
        prob, _ = test.to_problem(run.dtype)
        scenes = prob.subset(relabellings(prob)[0])  # the distinct scenes, as the planner rows plan them
        known = torch.as_tensor(table.fitness(models_key(test.spec.world(), rule), scenes.starts, scenes.jammer))
        ga_s = seconds_per_run(test)
        best = run.params_for("best").planner_config(rule)
        cma = run.params_for("cmaes").planner_config(rule)
        cma_stages = cma.stages if isinstance(cma, HybridConfig) else (cma,)
        own = (_cmaes_budget(best.stages) / _cmaes_budget(cma_stages), best.runs)
        for scale, runs in VARIANTS if own in VARIANTS else (*VARIANTS, own):
            stages = tuple(
                dataclasses.replace(st, budget=round(st.budget * scale)) if isinstance(st, CMAESConfig) else st
                for st in cma_stages
            )
            # algo=best's own row: its own stages (under rule 1 no GA warm start), else the scaled ones
            planner = best if (scale, runs) == own else dataclasses.replace(best, stages=stages, runs=runs)
            t0 = time.perf_counter()
            sol = plan_epoch(scenes, planner, generator=torch.Generator().manual_seed(run.seed))
            seconds = time.perf_counter() - t0
            sc = sol.score
            ratio = torch.where(sc.feasible, sc.fitness.double() / known, torch.zeros_like(known))
            row = {
                "preset": preset,
                "rule": rule,
                "scale": scale,
                "runs": runs,
                "algo_best": (scale, runs) == own,
                "evaluations": planner.budget * runs,  # per scene, the seeds' polish aside
                "seconds": seconds,
                "scenes": scenes.n_scenarios,
                "s_per_scene": seconds / scenes.n_scenarios,
                "ga_s_per_scene": ga_s,
                "best_known_ratio": float(ratio.mean()),
                "within_5pct": 100.0 * float((ratio >= 0.95).double().mean()),
            }
            rows.append(row)
            print(json.dumps(row), flush=True)
    return rows


def write_page(rows: list[dict]) -> None:
    part = [
        "`python scripts/planner_budget.py` (evaluate.py's threads): `algo=best`'s search with `algo=cmaes`'s CMA-ES "
        "budgets scaled (x) and independent runs, on the test scenes of each preset. Time per scene "
        "(evaluate.py's s / decision) and over the GA's on this machine; the mean of F / F_best "
        "and the share of scenes within 5 % of the best known plan (`assets/best_known.csv`). "
        "**Bold**: `algo=best`'s setting (its own stages: under rule 1 a CMA-ES of a quarter of `algo=cmaes`'s "
        "evaluations without its GA warm start). " + dr.made("planner_budget", OUT),
        "",
        "| preset | rule | x budget | runs | evaluations / scene | s / scene | x GA's time | x best known "
        "| within 5 % |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        b = "**" if r["algo_best"] else ""
        part.append(
            f"| {r['preset']} | {r['rule']} | {b}{r['scale']:g}{b} | {b}{r['runs']}{b} | {r['evaluations']:,} | "
            f"{r['s_per_scene']:.1e} | {r['s_per_scene'] / r['ga_s_per_scene']:.1f} | {r['best_known_ratio']:.3f} | "
            f"{b}{r['within_5pct']:.0f} %{b} |"
        )
    da.write_between(PAGE, MARK, part)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--no-run", action="store_true", help="write the page from the stored results")
    ap.add_argument("--rules", type=int, nargs="+", default=[1, 2, 3])
    args = ap.parse_args(argv)
    if not args.no_run:
        rows = [r for name, ov in PRESETS.items() for r in measure(name, ov, args.rules)]
        os.makedirs(OUT, exist_ok=True)
        with open(JSON, "w") as f:
            json.dump(rows, f, indent=1)
        dr.stamp("planner_budget", OUT)
    with open(JSON) as f:
        write_page(json.load(f))
    print(f"[planner_budget] {PAGE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
