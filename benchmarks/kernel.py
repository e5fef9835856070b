"""Radio-kernel throughput: swarm-timeslot evaluations per second.

    python benchmarks/kernel.py            # CPU (and CUDA when present), batches 1e3 .. 1e6
    python benchmarks/kernel.py --quick    # smaller batches and fewer repeats (CI smoke run)

Eager rows, then (unless --no-compile) the same through torch.compile (``radio.set_compile``;
the warm-up call of each batch size includes the compilation and is not timed).

One evaluation = one swarm of N = 4 UAVs at one timeslot: 12 directed links, routed-link mask,
C_avg, C_min, fitness. Compares against ``benchmarks/reference.py`` (plain per-sample Python of
the same formulas) measured in the same run. Prints a table, then one JSON line of the figures.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time

import torch

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from benchmarks import reference  # noqa: E402
from uavswarm import (  # noqa: E402
    RadioConfig,
    link_metrics,
    nulls_toward,
    set_threads,  # noqa: E402
)
from uavswarm.physics import radio


def make_batch(b: int, device, dtype, seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    pos = (torch.rand(b, 4, 2, generator=g, dtype=dtype) * 60).to(device)
    jam = torch.stack([torch.rand(b, generator=g, dtype=dtype) * 120, torch.full((b,), 500.0, dtype=dtype)], -1).to(
        device
    )
    return pos, nulls_toward(pos, jam), jam


def _sync(device):
    if device.type == "cuda":
        torch.cuda.synchronize()


def _rss_peak_reset():
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def _rss_kib(field: str) -> int | None:
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(field + ":"):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


def time_kernel(b, device, dtype, cfg, links, repeats):
    pos, nul, jam = make_batch(b, device, dtype)
    link_metrics(pos, nul, jam, cfg, links)  # warm-up
    _sync(device)
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        m = link_metrics(pos, nul, jam, cfg, links)
        m.fitness.sum().item()
        _sync(device)
        best = min(best, time.perf_counter() - t0)
    return b / best


def time_grad(b, device, dtype, cfg, links, repeats):
    """Forward and backward of log F with respect to positions and nulls (the out-of-place path)."""
    pos, nul, jam = make_batch(b, device, dtype)
    pos.requires_grad_(True)
    nul.requires_grad_(True)
    best = float("inf")
    for k in range(repeats + 1):
        t0 = time.perf_counter()
        torch.log(link_metrics(pos, nul, jam, cfg, links).fitness).sum().backward()
        _sync(device)
        if k:  # the first is the warm-up
            best = min(best, time.perf_counter() - t0)
        pos.grad = nul.grad = None
    return b / best


def peak_memory_mib(b, device, dtype, cfg, links):
    """Extra peak memory of one call on a batch of b (inputs excluded)."""
    pos, nul, jam = make_batch(b, device, dtype)
    if device.type == "cuda":
        torch.cuda.synchronize()
        torch.cuda.reset_peak_memory_stats()
        base = torch.cuda.memory_allocated()
        link_metrics(pos, nul, jam, cfg, links).fitness.sum().item()
        return (torch.cuda.max_memory_allocated() - base) / 2**20
    before = _rss_kib("VmRSS")
    if before is None or not _rss_peak_reset():
        return None
    link_metrics(pos, nul, jam, cfg, links).fitness.sum().item()
    return max(0, _rss_kib("VmHWM") - before) / 1024


def time_reference(n, cfg, links):
    pos, nul, jam = make_batch(n, torch.device("cpu"), torch.float64, seed=1)
    p, t, j = pos.tolist(), nul.tolist(), jam.tolist()
    t0 = time.perf_counter()
    for i in range(n):
        reference.link_metrics(p[i], t[i], j[i], cfg, links)
    return n / (time.perf_counter() - t0)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="batches up to 1e5, fewer repeats")
    ap.add_argument("--preset", default="standard", choices=list(RadioConfig.PRESETS))
    ap.add_argument("--links", default="routed", choices=["routed", "all"])
    ap.add_argument("--dtype", default="float32", choices=["float32", "float64"])
    ap.add_argument("--devices", default="auto", help="comma list (cpu,cuda) or auto")
    ap.add_argument("--no-compile", action="store_true", help="skip the torch.compile rows")
    ap.add_argument("--threads", default="auto", help="torch threads: auto (uavswarm.threads) or an int")
    args = ap.parse_args(argv)
    set_threads(args.threads)

    cfg = RadioConfig.preset(args.preset)
    dtype = getattr(torch, args.dtype)
    devices = (
        ["cpu"] + (["cuda"] if torch.cuda.is_available() else []) if args.devices == "auto" else args.devices.split(",")
    )
    batches = [10**3, 10**4, 10**5] + ([] if args.quick else [10**6])
    repeats = 3 if args.quick else 5
    ref_n = 300 if args.quick else 2000

    ref_rate = time_reference(ref_n, cfg, args.links)
    machine = (
        f"{platform.machine()} {platform.processor() or ''}".strip()
        + f", {os.cpu_count()} cores, torch {torch.__version__}"
    )
    print(f"uavswarm radio kernel: N=4, links={args.links}, preset={args.preset}, {args.dtype}")
    print(f"machine: {machine}, torch threads {torch.get_num_threads()}")
    print(f"per-sample Python reference: {ref_rate:,.0f} evaluations/s ({ref_n} samples)")
    print(f"{'device':<8}{'kernel':<10}{'batch':>10}{'evals/s':>16}{'x reference':>14}")
    results = {
        "reference_evals_per_s": ref_rate,
        "links": args.links,
        "preset": args.preset,
        "dtype": args.dtype,
        "machine": machine,
        "rates": {},
        "peak_mem_mib_per_1e6": {},
    }
    for dev_name in devices:
        device = torch.device(dev_name)
        if device.type == "cuda":
            results["gpu"] = torch.cuda.get_device_name(device)
        for mode in ["eager"] + ([] if args.no_compile else ["compiled"]):
            radio.set_compile(mode == "compiled")
            try:
                for b in batches:
                    rate = time_kernel(b, device, dtype, cfg, args.links, repeats)
                    key = f"{dev_name}_{b}" if mode == "eager" else f"{dev_name}_compiled_{b}"
                    results["rates"][key] = rate
                    print(f"{dev_name:<8}{mode:<10}{b:>10.0e}{rate:>16,.0f}{rate / ref_rate:>14,.0f}")
            finally:
                radio.set_compile(False)
        for b in [10**3, 10**4, 10**5]:  # the differentiable path: forward + backward per evaluation
            rate = time_grad(b, device, dtype, cfg, args.links, repeats)
            results["rates"][f"{dev_name}_grad_{b}"] = rate
            print(f"{dev_name:<8}{'grad':<10}{b:>10.0e}{rate:>16,.0f}{rate / ref_rate:>14,.0f}  (forward + backward)")
        mem_b = batches[-1]
        mem = peak_memory_mib(mem_b, device, dtype, cfg, args.links)
        if mem is not None:
            per_1e6 = mem * 1e6 / mem_b
            results["peak_mem_mib_per_1e6"][dev_name] = per_1e6
            print(
                f"{dev_name:<8} peak extra memory for a batch of {mem_b:.0e}: {mem:,.1f} MiB "
                f"({per_1e6:,.0f} MiB per 1e6; the result alone holds 16+16+4 values per sample)"
            )
    print(json.dumps(results))
    return results


if __name__ == "__main__":
    main()
