"""The UAV antennas compared: the paper's null-steering pattern, the 2-element endfire array, an
isotropic antenna and adaptive arrays (ULA / UCA), in the paper's scene and against two jammers.

    python benchmarks/antennas.py              # both scenes, rules 1-3, GA at the paper's budget
    python benchmarks/antennas.py --quick      # 20 scenes, rule 2, a small GA

Scenes: ``paper`` = the authors' 100 test inputs (4 UAVs, one static jammer; the world preset
``paper_array``'s scenes); ``two_jammers`` = 50 scenes of ``swarm8_two_jammers`` (8 UAVs, jammers
north and south). Every antenna faces the same scenes. Per antenna, scene and rule: the mean
fitness (and mean log10 F) of the formation-keeping plan (no planning) and of the GA at the
paper's budget (50 x 50), the GA's gain over the paper pattern's GA, and the kernel's throughput
(evaluations/s of one swarm at one timeslot, batch 20,000) with the ratio to the paper pattern's,
measured in the same run. The arrays cost more per evaluation: they beamform per link (M
elements, the J jammers' responses) where a pattern reads one gain per angle.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time

import torch

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from uavswarm import RadioConfig, link_metrics, set_threads  # noqa: E402
from uavswarm.physics.antenna import ArrayAntenna, NullSteeringPattern, OmniPattern, TwoElementNullPattern  # noqa: E402
from uavswarm.planners.ga import GAConfig  # noqa: E402
from uavswarm.planners.scenarios import null_to_jammer, progressing  # noqa: E402
from uavswarm.problems.worlds import WorldConfig  # noqa: E402

ANTENNAS = {
    "paper (null-steering)": NullSteeringPattern(),
    "2-element endfire": TwoElementNullPattern(),
    "omni": OmniPattern(),
    "ULA-4": ArrayAntenna("ula", 4),
    "UCA-4": ArrayAntenna("uca", 4),
    "UCA-6": ArrayAntenna("uca", 6),
    "ULA-8": ArrayAntenna("ula", 8),
}
SCENES = {
    "paper": WorldConfig(
        label="paper_array", n_uavs=4, jammers=((0.0, 120.0, 500.0, 500.0),), scenes=100, inputs="paper"
    ),
    "two_jammers": WorldConfig(
        label="swarm8_two_jammers",
        n_uavs=8,
        jammers=((0.0, 170.0, 500.0, 500.0), (0.0, 170.0, -420.0, -420.0)),
        scenes=50,
    ),
}


def throughput(cfg: RadioConfig, n: int, j: int, b: int = 20_000) -> float:
    g = torch.Generator().manual_seed(0)
    pos = torch.rand(b, n, 2, generator=g) * 60.0
    jam = torch.tensor([[60.0, 500.0], [60.0, -440.0]])[:j].expand(b, j, 2)
    link_metrics(pos[:512], "strongest", jam[:512], cfg, multi_jammer=True, keep_links=False)
    best = math.inf
    for _ in range(3):
        t0 = time.perf_counter()
        link_metrics(pos, "strongest", jam, cfg, multi_jammer=True, keep_links=False)
        best = min(best, time.perf_counter() - t0)
    return b / best


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="20 scenes, rule 2, a small GA")
    ap.add_argument("--rules", type=int, nargs="+", default=None)
    ap.add_argument("--antennas", nargs="+", default=list(ANTENNAS), choices=list(ANTENNAS))
    ap.add_argument("--threads", default="auto")
    args = ap.parse_args(argv)
    threads = set_threads(args.threads if args.threads == "auto" else int(args.threads))
    rules = args.rules or ([2] if args.quick else [1, 2, 3])
    ga = GAConfig(population=20, generations=10) if args.quick else GAConfig()
    rows, t_all = [], time.perf_counter()
    for scene, world in SCENES.items():
        if args.quick:
            world = WorldConfig(**{**world.__dict__, "scenes": 20})
        for name in args.antennas:
            cfg = RadioConfig.preset("standard", uav_antenna=ANTENNAS[name])
            rate = throughput(cfg, world.n_uavs, world.n_jammers)
            for rule in rules:
                prob = world.problems(rule, cfg)
                base = null_to_jammer(prob).score
                t0 = time.perf_counter()
                sol = progressing(prob, ga, generator=torch.Generator().manual_seed(0))
                rows.append(
                    {
                        "scene": scene,
                        "antenna": name,
                        "rule": rule,
                        "evals_per_s": rate,
                        "formation_F": float(base.fitness.double().mean()),
                        "formation_log10F": float(torch.log10(1 + base.fitness.double()).mean()),
                        "ga_F": float(sol.score.fitness.double().mean()),
                        "ga_log10F": float(torch.log10(1 + sol.score.fitness.double()).mean()),
                        "ga_feasible_pct": float(sol.score.feasible.double().mean() * 100),
                        "ga_s": time.perf_counter() - t0,
                    }
                )
    for r in rows:
        ref = (
            next(
                x
                for x in rows
                if x["scene"] == r["scene"] and x["rule"] == r["rule"] and x["antenna"] == "paper (null-steering)"
            )
            if "paper (null-steering)" in args.antennas
            else r
        )
        r["ga_over_paper"] = r["ga_F"] / ref["ga_F"]
        r["rate_over_paper"] = r["evals_per_s"] / ref["evals_per_s"]
    print(
        f"machine: {platform.machine()} {platform.processor() or ''}, {threads} torch threads, "
        f"torch {torch.__version__}, "
        f"GA {ga.population} x {ga.generations}"
    )
    print(
        "| scene | rule | antenna | formation F | GA F | GA log10 F | GA / paper pattern | GA feasible | "
        "kernel evals/s | / paper pattern |"
    )
    print("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        print(
            f"| {r['scene']} | {r['rule']} | {r['antenna']} | {r['formation_F']:.3g} | {r['ga_F']:.3g} | "
            f"{r['ga_log10F']:.2f} | {r['ga_over_paper']:.3g}x | {r['ga_feasible_pct']:.0f} % | "
            f"{r['evals_per_s']:.3g} | {r['rate_over_paper']:.2f} |"
        )
    out = {"rows": rows, "threads": threads, "seconds": time.perf_counter() - t_all, "quick": args.quick}
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
