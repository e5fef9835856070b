"""The exhaustive search: branch and bound against scoring every plan, on the data-set scenes.

    python benchmarks/exhaustive.py            # 300 scenes per (preset, rule)
    python benchmarks/exhaustive.py --quick    # 20 (CI smoke run)

``uavswarm.planners.exhaustive.exhaustive_discrete`` bounds each prefix of a plan (the cells of
UAVs 0 .. N-2) and each plan from the link-budget tables, and scores exactly only the plans whose
bound may still beat the best key found. The reference, measured in the same run on the same
scenes, is scoring every one of the 16^4 plans through the same tables
(``every_plan_keys``, the search as it was before the bounds). Both must find the same plan, bit
for bit; the table says so per row.

Scenes: distinct scenes of the paper's discrete data set (``discrete_runs``: a jammer position and
4 start cells of the start grid; the 24 orderings of each are searched once), drawn evenly.
Per (preset, rule): scenes/s of each, the ratio, the share of plans scored exactly, and the time a
whole data set (12,740 distinct scenes) takes at the search's rate. Prints a table, then one JSON
line.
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

from uavswarm import RadioConfig, set_threads  # noqa: E402
from uavswarm.planners import exhaustive  # noqa: E402
from uavswarm.problems.epoch import EpochProblem  # noqa: E402
from uavswarm.problems.inputs import discrete_runs  # noqa: E402


def measure(preset: str, rule: int, scenes: int) -> dict:
    starts, jam = discrete_runs()
    prob = EpochProblem(starts, jam, rule, RadioConfig.preset(preset))
    first, _, _ = exhaustive.relabellings(prob)
    pick = first[torch.linspace(0, first.numel() - 1, scenes).round().long()]
    sub = prob.subset(pick)
    scored = []
    keys_of = exhaustive._plan_keys

    def counting(*a):
        scored.append(a[4].shape[0] * a[4].shape[1])
        return keys_of(*a)

    exhaustive._plan_keys = counting
    try:
        t0 = time.perf_counter()
        sol = exhaustive.exhaustive_discrete(sub)
        search_s = time.perf_counter() - t0
    finally:
        exhaustive._plan_keys = keys_of
    t0 = time.perf_counter()
    same = True
    for part in torch.arange(scenes).split(25):  # the reference holds S x 65,536 keys: 25 scenes at a time
        digits, keys = exhaustive.every_plan_keys(sub.subset(part))
        want = sub.target_cell.grid(sub.geometry.grid_n)[digits[keys.max(dim=1).indices]]
        same &= torch.equal(sol.finals[part], want)
    reference_s = time.perf_counter() - t0
    plans = exhaustive.plan_count(sub) * scenes
    return {
        "search_scenes_per_s": scenes / search_s,
        "reference_scenes_per_s": scenes / reference_s,
        "speedup": reference_s / search_s,
        "scored_pct": 100.0 * sum(scored) / plans,
        "data_set_s": first.numel() * search_s / scenes,
        "same_plans": bool(same),
    }


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="20 scenes per case (a smoke run)")
    ap.add_argument("--scenes", type=int, default=None, help="scenes per case (default 300; --quick 20)")
    ap.add_argument("--threads", type=int, default=None)
    args = ap.parse_args(argv)
    set_threads(args.threads or os.cpu_count())
    scenes = args.scenes or (20 if args.quick else 300)
    machine = f"{platform.machine()}, {os.cpu_count()} cores, torch {torch.__version__}"
    print(f"the exhaustive search, {scenes} data-set scenes per case, 65,536 plans each; machine: {machine}")
    print(
        f"{'preset':>9} {'rule':>4} {'search /s':>10} {'every plan /s':>14} {'ratio':>6} "
        f"{'scored %':>9} {'data set s':>11} {'same plans':>11}"
    )
    rows = []
    for preset in ("standard", "released"):
        for rule in (1, 2, 3):
            r = measure(preset, rule, scenes)
            rows.append({"preset": preset, "rule": rule, **r})
            print(
                f"{preset:>9} {rule:>4} {r['search_scenes_per_s']:>10.1f} {r['reference_scenes_per_s']:>14.1f} "
                f"{r['speedup']:>6.1f} {r['scored_pct']:>9.2f} {r['data_set_s']:>11.0f} {str(r['same_plans']):>11}"
            )
    out = {"machine": machine, "scenes": scenes, "rows": rows}
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
