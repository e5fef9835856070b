"""Radio-kernel throughput against the swarm size N (evaluations/s, one swarm at one timeslot).

    python benchmarks/scaling.py                 # N = 4, 8, 16, 32, 64; table, figure, JSON
    python benchmarks/scaling.py --quick         # smaller batches, N up to 32

For each N: ``link_metrics`` with routed links (the default; the kernel picks the unrolled
path below ``radio.kernels.DENSE_FROM_N`` UAVs and the tensorized one from it), the same with all
links, both routed paths forced (the unrolled one up to 32 UAVs), and the baseline measured in
the same run: ``benchmarks/reference.plain_all_links``, the plain batch-first eager torch kernel
over all N(N-1) links (no routing). Routed links need all-pairs shortest paths (Floyd-Warshall:
N^3 per swarm against N^2 links), so the routed/plain ratio falls with N; the table states the
cost growth (the log-log slope of seconds per evaluation between the two largest N) and
``--figure`` draws it.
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

from benchmarks import reference  # noqa: E402
from uavswarm import RadioConfig, link_metrics, nulls_toward, set_threads  # noqa: E402
from uavswarm.physics import radio


def swarms(b: int, n: int, seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    side = 60.0 * math.sqrt(n / 4)  # the paper's density: 4 UAVs per 60 m x 60 m
    pos = torch.rand(b, n, 2, generator=g) * side
    jam = torch.stack([torch.rand(b, generator=g) * 2 * side, torch.full((b,), 500.0 + side)], -1)
    return pos, nulls_toward(pos, jam), jam


def rate(fn, b: int, repeats: int, min_s: float = 0.2) -> float:
    fn()  # warm-up
    best = math.inf
    for _ in range(repeats):
        t0, k = time.perf_counter(), 0
        while True:
            fn()
            k += 1
            dt = time.perf_counter() - t0
            if dt >= min_s:
                break
        best = min(best, dt / k)
    return b / best


def forced(dense_from: int):
    """Run the kernel with another unrolled/tensorized threshold (restored afterwards)."""

    class _Ctx:
        def __enter__(self):
            self.old = radio.kernels.DENSE_FROM_N
            radio.kernels.DENSE_FROM_N = dense_from

        def __exit__(self, *exc):
            radio.kernels.DENSE_FROM_N = self.old

    return _Ctx()


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=None)
    ap.add_argument("--quick", action="store_true", help="N up to 32, smaller batches, fewer repeats")
    ap.add_argument("--preset", default="standard", choices=list(RadioConfig.PRESETS))
    ap.add_argument("--figure", default=os.path.join(ROOT, "results", "kernel_scaling.png"))
    ap.add_argument("--threads", default="auto", help="torch threads: auto (uavswarm.threads) or an int")
    args = ap.parse_args(argv)
    threads = set_threads(args.threads)
    sizes = args.sizes or ([4, 8, 16, 32] if args.quick else [4, 8, 16, 32, 64])
    repeats = 2 if args.quick else 3
    budget = 1 << (19 if args.quick else 21)  # values per timed batch, about N^2 per swarm
    cfg = RadioConfig.preset(args.preset)
    machine = f"{platform.machine()}, {os.cpu_count()} cores, torch {torch.__version__}, threads {threads}"
    print(f"uavswarm radio kernel against the swarm size; preset={args.preset}, float32; machine: {machine}")
    print(
        f"{'N':>4}{'batch':>8}{'routed':>12}{'all links':>12}{'unrolled':>12}{'tensorized':>12}{'plain all':>12}"
        f"{'routed/plain':>14}"
    )
    rows = []
    for n in sizes:
        b = max(64, min(1 << 16, budget // (n * n)))
        pos, nul, jam = swarms(b, n)
        row = {"n": n, "batch": b}
        row["routed"] = rate(lambda: link_metrics(pos, nul, jam, cfg, "routed"), b, repeats)
        row["all"] = rate(lambda: link_metrics(pos, nul, jam, cfg, "all"), b, repeats)
        if n <= 32:
            with forced(10**9):
                row["unrolled"] = rate(lambda: link_metrics(pos, nul, jam, cfg, "routed"), b, repeats)
        with forced(2):
            row["tensorized"] = rate(lambda: link_metrics(pos, nul, jam, cfg, "routed"), b, repeats)
        row["plain_all"] = rate(lambda: reference.plain_all_links(pos, nul, jam, cfg), b, repeats)
        row["routed_over_plain"] = row["routed"] / row["plain_all"]
        rows.append(row)
        fmt = lambda k: f"{row[k]:>12.3g}" if k in row else f"{'-':>12}"  # noqa: E731
        print(
            f"{n:>4}{b:>8}{fmt('routed')}{fmt('all')}{fmt('unrolled')}{fmt('tensorized')}{fmt('plain_all')}"
            f"{row['routed_over_plain']:>14.2f}",
            flush=True,
        )
    out = {"machine": machine, "preset": args.preset, "rows": rows, "dense_from_n": radio.kernels.DENSE_FROM_N}
    if len(rows) >= 2:
        a, z = rows[-2], rows[-1]
        slope = lambda k: math.log(a[k] / z[k]) / math.log(z["n"] / a["n"])  # noqa: E731  (cost ~ N^slope)
        out["cost_growth"] = {k: slope(k) for k in ("routed", "all", "plain_all")}
        print(
            f"cost per evaluation grows as N^{out['cost_growth']['routed']:.2f} (routed), "
            f"N^{out['cost_growth']['all']:.2f} (all links), N^{out['cost_growth']['plain_all']:.2f} (plain) "
            f"between N = {a['n']} and {z['n']}"
        )
    if args.figure:
        _figure(rows, args.figure, machine)
        out["figure"] = args.figure
    print(json.dumps(out))
    return out


def _figure(rows, path, machine):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from uavswarm.problems.plots import save

    fig, ax = plt.subplots(figsize=(6, 4.2))
    for key, label in (
        ("routed", "routed (auto path)"),
        ("all", "all links"),
        ("unrolled", "routed, unrolled"),
        ("tensorized", "routed, tensorized"),
        ("plain_all", "plain eager all links"),
    ):
        pts = [(r["n"], r[key]) for r in rows if key in r]
        ax.loglog([p[0] for p in pts], [p[1] for p in pts], "o-", label=label, base=2)
    ax.set_xlabel("UAVs N")
    ax.set_ylabel("swarm evaluations / s")
    ax.set_title(f"Radio kernel against swarm size\n{machine}", fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save(fig, path)


if __name__ == "__main__":
    main()
