"""The benchmarks run (quick mode) and print their figures: a table, then one JSON line."""

import json
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_kernel_benchmark_quick_prints_a_json_line():
    out = subprocess.run(
        [sys.executable, os.path.join(ROOT, "benchmarks", "kernel.py"), "--quick", "--devices", "cpu", "--no-compile"],
        capture_output=True, text=True, timeout=300, check=True,
    ).stdout
    lines = out.strip().splitlines()
    assert "evals/s" in out
    figures = json.loads(lines[-1])
    assert figures["links"] == "routed" and figures["reference_evals_per_s"] > 0
    assert set(figures["rates"]) == {"cpu_1000", "cpu_10000", "cpu_100000"}
    # the batched kernel beats the per-sample loop at every batch size (by ~100x or more in practice)
    assert all(rate > figures["reference_evals_per_s"] for rate in figures["rates"].values())


def test_ga_benchmark_quick_prints_a_json_line():
    out = subprocess.run(
        [sys.executable, os.path.join(ROOT, "benchmarks", "ga.py"), "--quick", "--rule", "3", "--exhaustive-runs", "3"],
        capture_output=True, text=True, timeout=600, check=True,
    ).stdout
    figures = json.loads(out.strip().splitlines()[-1])
    assert figures["rule"] == 3 and figures["runs"] == 637 and not figures["full_set_measured"]
    assert figures["speedup"] > 1 and figures["wall_s"] > 0
    assert figures["ga_mean_fitness"] > figures["null_to_jammer_mean_fitness"]
    assert 0 < figures["ga_over_optimum_mean"] <= 1 + 1e-5


def test_sl_benchmark_quick_prints_a_json_line():
    out = subprocess.run([sys.executable, os.path.join(ROOT, "benchmarks", "sl.py"), "--quick", "--learners", "knn"],
                         capture_output=True, text=True, timeout=600, check=True).stdout
    figures = json.loads(out.strip().splitlines()[-1])
    knn = figures["learners"]["knn"]
    assert figures["train_rows"] == 10_920 and figures["test_rows"] == 2_400
    assert knn["decisions_per_s"] > 0 and knn["repaired_collision_pct"] == 0.0


def test_env_benchmark_quick_prints_a_json_line():
    out = subprocess.run([sys.executable, os.path.join(ROOT, "benchmarks", "env.py"), "--quick", "--devices", "cpu"],
                         capture_output=True, text=True, timeout=600, check=True).stdout
    figures = json.loads(out.strip().splitlines()[-1])
    assert set(figures["env_steps_per_s"]) == {"cpu_1", "cpu_64", "cpu_1024"}
    assert figures["ppo_steps_per_s"]["cpu_256"] > 0 and figures["reference_steps_per_s"] > 0
    # the batched environment beats the per-environment Python step once it has a batch
    assert figures["env_steps_per_s"]["cpu_1024"] > 10 * figures["reference_steps_per_s"]
