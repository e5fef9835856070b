"""The benchmarks run (quick mode) and print their figures: a table, then one JSON line."""

import json
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_kernel_benchmark_quick_prints_a_json_line():
    out = subprocess.run(
        [sys.executable, os.path.join(ROOT, "benchmarks", "kernel.py"), "--quick", "--devices", "cpu"],
        capture_output=True, text=True, timeout=300, check=True,
    ).stdout
    lines = out.strip().splitlines()
    assert "evals/s" in out
    figures = json.loads(lines[-1])
    assert figures["links"] == "routed" and figures["reference_evals_per_s"] > 0
    assert set(figures["rates"]) == {"cpu_1000", "cpu_10000", "cpu_100000"}
    # the batched kernel beats the per-sample loop at every batch size (by ~100x or more in practice)
    assert all(rate > figures["reference_evals_per_s"] for rate in figures["rates"].values())
