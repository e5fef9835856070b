"""GA throughput: wall time to generate the full discrete GA data set for one rule.

    python benchmarks/ga.py                 # rule 2: 12,740 runs, pop 50, 50 generations, 6 timeslots
    python benchmarks/ga.py --rule 3 --quick   # a 1/20 subset (CI smoke run)

Reports: the wall time of ``uavswarm.learning.datasets.generate`` for the whole set; the same GA done the
simple way (a plain Python GA evaluating one individual at a time with the per-sample
reference of ``benchmarks/reference.py``) on a few runs, extrapolated per run, and the ratio;
the GA's mean fitness against the ``null_to_jammer`` and ``random`` baselines on the same runs;
and the GA's gap to the exact optimum of the discrete target grid (exhaustive search over
16^4 plans) on a subset. Prints a table, then one JSON line of its figures.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import random
import sys
import tempfile
import time

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from benchmarks import reference  # noqa: E402
from uavswarm import (
    RadioConfig,  # noqa: E402
    set_threads,  # noqa: E402
)
from uavswarm.learning.datasets import DatasetSpec, generate, load  # noqa: E402
from uavswarm.physics.geometry import check_collisions  # noqa: E402
from uavswarm.planners.ga import GAConfig  # noqa: E402
from uavswarm.planners.scenarios import exhaustive_discrete, null_to_jammer, random_finals  # noqa: E402
from uavswarm.problems.epoch import EpochProblem  # noqa: E402


def per_individual_ga(starts, jammer, rule, cfg: GAConfig, radio: RadioConfig, rng: random.Random):
    """The simple way: Python lists, one individual and one timeslot at a time (as DEAP would)."""
    grid_x, grid_y = [60.0, 80.0, 100.0, 120.0], [0.0, 20.0, 40.0, 60.0]
    n = len(starts)
    nulls_at = lambda p: [reference.bearing(q, jammer) for q in p]  # noqa: E731

    def fitness(ind):
        finals = [(ind[2 * i], ind[2 * i + 1]) for i in range(n)]
        traj = [
            [(s[0] + t / 5 * (f[0] - s[0]), s[1] + t / 5 * (f[1] - s[1])) for s, f in zip(starts, finals)]
            for t in range(6)
        ]
        fit = sum(reference.link_metrics(p, nulls_at(p), jammer, radio)[4] for p in traj) / 6
        tt = torch.tensor(traj, dtype=torch.float64)
        ok = rule == 1 or not bool(check_collisions(tt, rule).violated)
        return fit if ok else -1.0

    def rand_ind():
        return [rng.choice(grid_x) if g % 2 == 0 else rng.choice(grid_y) for g in range(2 * n)]

    pop = [rand_ind() for _ in range(cfg.population)]
    fits = [fitness(i) for i in pop]
    for _ in range(cfg.generations):
        sel = [max(rng.sample(range(len(pop)), cfg.tournament_size), key=lambda k: fits[k]) for _ in pop]
        off = [list(pop[k]) for k in sel]
        for a, b in zip(off[::2], off[1::2]):
            if rng.random() < cfg.cxpb:
                for g in range(len(a)):
                    if rng.random() < cfg.swap_prob:
                        a[g], b[g] = b[g], a[g]
        for ind in off:
            if rng.random() < cfg.mutpb:
                for g in range(len(ind)):
                    if rng.random() < cfg.gene_mutpb:
                        ind[g] = rng.choice(grid_x) if g % 2 == 0 else rng.choice(grid_y)
        best = max(range(len(pop)), key=lambda k: fits[k])
        off_fits = [fitness(i) for i in off]
        worst = min(range(len(off)), key=lambda k: off_fits[k])
        off[worst], off_fits[worst] = pop[best], fits[best]
        pop, fits = off, off_fits
    return max(fits)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rule", type=int, default=2, choices=[1, 2, 3])
    ap.add_argument("--preset", default="standard", choices=list(RadioConfig.PRESETS))
    ap.add_argument("--quick", action="store_true", help="1/20 of the runs, 1 reference run, 8 exhaustive runs")
    ap.add_argument("--reference-runs", type=int, default=None)
    ap.add_argument("--exhaustive-runs", type=int, default=None)
    ap.add_argument("--threads", default="auto", help="torch threads: auto (uavswarm.threads) or an int")
    args = ap.parse_args(argv)
    set_threads(args.threads)

    cfg = GAConfig()
    radio = RadioConfig.preset(args.preset)
    runs = (0, 12740, 20) if args.quick else None
    spec = DatasetSpec(kind="discrete", rule=args.rule, radio=args.preset, ga=cfg, seed=0, runs=runs)
    machine = (
        f"{platform.machine()}, {os.cpu_count()} cores, torch {torch.__version__}, threads {torch.get_num_threads()}"
    )
    print(
        f"uavswarm GA data-set benchmark: discrete set, rule {args.rule}, preset {args.preset}, "
        f"pop {cfg.population}, {cfg.generations} generations, 6 timeslots"
    )
    print(f"machine: {machine}")

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        path = generate(spec, os.path.join(tmp, "set.npz"), progress=not args.quick)
        wall = time.perf_counter() - t0
        data = load(path)
    n_runs = int(data.run_index.max()) + 1
    per_run = wall / n_runs
    first = np.nonzero(data.perm_index == 0)[0]  # one row per run, in run order
    ga_fit = data.fitness[first]

    starts = torch.from_numpy(data.features[first, 2:].reshape(-1, 4, 2).copy())
    jam = torch.from_numpy(data.features[first, :2].copy())
    prob = EpochProblem(starts, jam, args.rule, radio)
    n2j = null_to_jammer(prob).score
    rnd = random_finals(prob, generator=torch.Generator().manual_seed(0)).score

    n_ref = args.reference_runs or (1 if args.quick else 3)
    rng = random.Random(0)
    t0 = time.perf_counter()
    for r in range(n_ref):
        per_individual_ga([tuple(p) for p in starts[r].tolist()], tuple(jam[r].tolist()), args.rule, cfg, radio, rng)
    ref_per_run = (time.perf_counter() - t0) / n_ref

    n_ex = args.exhaustive_runs or (8 if args.quick else 100)
    pick = torch.linspace(0, n_runs - 1, n_ex).round().long().unique()
    ex = exhaustive_discrete(prob.subset(pick))
    gap = ga_fit[pick.numpy()] / ex.score.fitness.double().numpy()

    rows = [
        ("runs", f"{n_runs}", ""),
        ("wall time, batched GA (s)", f"{wall:.1f}", f"{per_run * 1e3:.2f} ms per run"),
        ("full set (12,740 runs), s", f"{per_run * 12740:.1f}", "extrapolated" if args.quick else "measured"),
        ("per-individual GA, s per run", f"{ref_per_run:.2f}", f"{n_ref} runs, plain Python"),
        ("speed-up", f"{ref_per_run / per_run:,.0f}x", ""),
        ("mean fitness: GA", f"{ga_fit.mean():.3e}", f"feasible {data.feasible[first].mean() * 100:.1f} %"),
        (
            "mean fitness: null_to_jammer",
            f"{n2j.fitness.double().mean():.3e}",
            f"feasible {n2j.feasible.double().mean() * 100:.1f} %",
        ),
        (
            "mean fitness: random",
            f"{rnd.fitness.double().mean():.3e}",
            f"feasible {rnd.feasible.double().mean() * 100:.1f} %",
        ),
        (
            "GA / exhaustive optimum",
            f"mean {gap.mean():.3f}",
            f"median {np.median(gap):.3f}, min {gap.min():.3f}, {len(pick)} runs",
        ),
    ]
    for k, v, note in rows:
        print(f"{k:<34}{v:>16}  {note}")
    out = {
        "rule": args.rule,
        "preset": args.preset,
        "runs": n_runs,
        "wall_s": wall,
        "full_set_s": per_run * 12740,
        "full_set_measured": not args.quick,
        "reference_s_per_run": ref_per_run,
        "speedup": ref_per_run / per_run,
        "ga_mean_fitness": float(ga_fit.mean()),
        "null_to_jammer_mean_fitness": float(n2j.fitness.double().mean()),
        "random_mean_fitness": float(rnd.fitness.double().mean()),
        "random_feasible_pct": float(rnd.feasible.double().mean() * 100),
        "ga_over_optimum_mean": float(gap.mean()),
        "ga_over_optimum_median": float(np.median(gap)),
        "exhaustive_runs": int(len(pick)),
        "machine": machine,
    }
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
