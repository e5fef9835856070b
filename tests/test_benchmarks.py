"""The benchmarks run (quick mode) and print their figures: a table, then one JSON line.

They check the output's form and the results that do not depend on the machine's load; the
speed ratios are benchmark figures (printed against the reference measured in the same run),
never asserted by a test: a loaded machine would fail it."""

import json
import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run_json(*args, timeout=600) -> tuple[str, dict]:
    out = subprocess.run(
        [sys.executable, *args], capture_output=True, text=True, timeout=timeout, check=True, cwd=ROOT
    ).stdout
    return out, json.loads(out.strip().splitlines()[-1])


def kernel_quick():
    return run_json(os.path.join(ROOT, "benchmarks", "kernel.py"), "--quick", "--devices", "cpu", "--no-compile")


def env_quick():
    return run_json(os.path.join(ROOT, "benchmarks", "env.py"), "--quick", "--devices", "cpu")


def test_kernel_benchmark_quick_prints_a_json_line():
    out, figures = kernel_quick()
    assert "evals/s" in out
    assert figures["links"] == "routed" and figures["reference_evals_per_s"] > 0
    assert set(figures["rates"]) == {
        "cpu_1000",
        "cpu_10000",
        "cpu_100000",
        "cpu_grad_1000",
        "cpu_grad_10000",
        "cpu_grad_100000",
    }
    assert all(rate > 0 for rate in figures["rates"].values())


def test_ga_benchmark_quick_prints_a_json_line():
    _, figures = run_json(os.path.join(ROOT, "benchmarks", "ga.py"), "--quick", "--rule", "3", "--exhaustive-runs", "3")
    assert figures["rule"] == 3 and figures["runs"] == 637 and not figures["full_set_measured"]
    assert figures["speedup"] > 0 and figures["wall_s"] > 0
    assert figures["ga_mean_fitness"] > figures["null_to_jammer_mean_fitness"]
    assert 0 < figures["ga_over_optimum_mean"] <= 1 + 1e-5


def test_sl_benchmark_quick_prints_a_json_line():
    _, figures = run_json(os.path.join(ROOT, "benchmarks", "sl.py"), "--quick", "--learners", "knn")
    knn = figures["learners"]["knn"]
    assert figures["train_rows"] == 10_920 and figures["test_rows"] == 2_400
    assert knn["decisions_per_s"] > 0 and knn["repaired_collision_pct"] == 0.0


def test_env_benchmark_quick_prints_a_json_line():
    _, figures = env_quick()
    assert set(figures["env_steps_per_s"]) == {"cpu_1", "cpu_64", "cpu_1024"}
    assert figures["ppo_steps_per_s"]["cpu_256"] > 0 and figures["reference_steps_per_s"] > 0
    assert isinstance(figures["threads"], int) and figures["threads"] >= 1


def test_planners_benchmark_quick_prints_a_json_line(tmp_path):
    out, figures = run_json(
        os.path.join(ROOT, "benchmarks", "planners.py"),
        "--quick",
        "--rules",
        "2",
        "--figure",
        str(tmp_path / "planners.png"),
    )
    rows = {r["planner"]: r for r in figures["rows"]}
    assert set(rows) == {
        "ga",
        "cmaes",
        "cmaes+ipop",
        "hybrid",
        "hybrid+polish",
        "hybrid+repair",
        "gradient",
        "algo=cmaes",
        "ga_time",
        "grid optimum",
    }
    assert figures["scenes"] == 20 and all(r["feasible"] == 1.0 for r in rows.values())
    assert rows["ga"]["ratio_to_ga"] == 1.0 and rows["hybrid"]["ratio_to_ga"] > 1.0
    # the repair lifts the same hybrid at the same budget; algo=cmaes spends 1,200 of the 2,500
    assert rows["hybrid+repair"]["ratio_to_ga"] > rows["hybrid"]["ratio_to_ga"]
    assert rows["algo=cmaes"]["evals_per_scene"] <= 1250 and rows["algo=cmaes"]["ratio_to_ga"] > 2.0
    assert all(0 < r["gap_to_best_mean"] <= 1.0 for r in rows.values())
    assert (tmp_path / "planners.png").stat().st_size > 10_000


def test_scaling_benchmark_prints_a_json_line(tmp_path):
    out, figures = run_json(
        os.path.join(ROOT, "benchmarks", "scaling.py"),
        "--quick",
        "--sizes",
        "4",
        "20",
        "--figure",
        str(tmp_path / "scaling.png"),
    )
    rows = {r["n"]: r for r in figures["rows"]}
    assert set(rows) == {4, 20} and all(r["routed"] > 0 and r["plain_all"] > 0 for r in rows.values())
    assert "unrolled" in rows[20] and "tensorized" in rows[4]  # both paths timed on both sides of the threshold
    assert set(figures["cost_growth"]) == {"routed", "all", "plain_all"}
    assert (tmp_path / "scaling.png").stat().st_size > 10_000


def test_ppo_benchmark_quick_trains_through_the_workflow_and_prints_its_curve(tmp_path):
    out, figures = run_json(
        os.path.join(ROOT, "benchmarks", "ppo.py"),
        "--quick",
        "--artifacts",
        str(tmp_path / "a"),
        "--out",
        str(tmp_path / "out"),
        "--figure",
        str(tmp_path / "curves.png"),
    )
    (r,) = figures["runs"]
    assert (r["rule"], r["seed"], r["source"]) == (2, 0, "trained here") and r["curve_points"] == 3  # BC, it. 1, 2
    assert r["ga_F"] > 0 and r["ratio"] == pytest.approx(r["ppo_F"] / r["ga_F"])
    assert r["collision_pct"] == 0.0 and r["executed"] == "through the safety layer"
    assert "| rule | seed | GA F |" in out and (tmp_path / "curves.png").stat().st_size > 10_000


def test_antenna_benchmark_quick_compares_every_antenna_in_both_scenes():
    out, figures = run_json(
        os.path.join(ROOT, "benchmarks", "antennas.py"),
        "--quick",
        "--antennas",
        "paper (null-steering)",
        "ULA-4",
        "omni",
    )
    assert "| scene | rule | antenna |" in out
    rows = {(r["scene"], r["antenna"]): r for r in figures["rows"]}
    assert set(rows) == {(s, a) for s in ("paper", "two_jammers") for a in ("paper (null-steering)", "ULA-4", "omni")}
    for r in figures["rows"]:
        assert r["rule"] == 2 and r["ga_feasible_pct"] == 100.0 and r["evals_per_s"] > 0
        assert r["ga_F"] >= r["formation_F"] * (1 - 1e-5)  # the GA starts from the formation plan
    paper = rows[("paper", "paper (null-steering)")]
    assert paper["ga_over_paper"] == 1.0 and paper["rate_over_paper"] == 1.0
    # against two jammers a single null leaves one jamming at full gain; the array nulls both
    assert rows[("two_jammers", "ULA-4")]["ga_over_paper"] > 100.0
    assert rows[("paper", "omni")]["ga_over_paper"] < 1.0  # without a null the jammer wins


def test_agents_benchmark_quick_prints_a_json_line():
    pytest.importorskip("stable_baselines3")
    out, figures = run_json(os.path.join(ROOT, "benchmarks", "agents.py"), "--quick", "--threads", "1")
    assert "agent-steps/s" in out
    assert {(r["n_uavs"], r["num_envs"]) for r in figures["agents"]} == {(8, 256), (8, 1024), (32, 256), (32, 1024)}
    assert all(r["agent_steps_per_s"] > 0 and r["reference_agent_steps_per_s"] > 0 for r in figures["agents"])
    assert all(v > 0 for v in figures["sb3"].values())


def test_safety_benchmark_prints_a_json_line_and_the_layer_never_breaks_the_rule():
    _, figures = run_json(os.path.join(ROOT, "benchmarks", "safety.py"), "--episodes", "40", "--threads", "1")
    rows = figures["rows"]
    assert len(rows) == 2 * 2 * 4 * 4  # worlds, rules, action kinds, variants
    layer = [r for r in rows if r["variant"] in ("backtracking alone", "projection + backtracking (the layer)")]
    assert all(r["broken_pct"] == 0.0 for r in layer)
    alone = [r for r in rows if r["variant"] == "projection alone"]
    assert max(r["broken_pct"] for r in alone) > 10.0  # the projection gives no guarantee

    def deviation(kind, variant, rule):
        return sum(
            r["mean_deviation_m"] for r in rows if (r["actions"], r["variant"], r["rule"]) == (kind, variant, rule)
        )

    # a noisy plan on the boundary: the projection takes away less of it than the backtracking alone
    for kind in ("plan+1m", "plan+4m"):
        assert deviation(kind, "projection + backtracking (the layer)", 3) < deviation(kind, "backtracking alone", 3)


def test_exhaustive_benchmark_quick_finds_the_same_plans_as_scoring_every_plan():
    out, figures = run_json(os.path.join(ROOT, "benchmarks", "exhaustive.py"), "--quick")
    assert "every plan /s" in out and figures["scenes"] == 20
    assert {(r["preset"], r["rule"]) for r in figures["rows"]} == {
        (p, r) for p in ("standard", "released") for r in (1, 2, 3)
    }
    for r in figures["rows"]:
        assert r["same_plans"]  # the bounds prune nothing that wins
        assert 0 < r["scored_pct"] < 100 and r["search_scenes_per_s"] > 0 and r["reference_scenes_per_s"] > 0


def test_meet_benchmark_decodes_the_reference_and_the_grid_and_never_lowers_a_plan():
    out, figures = run_json(os.path.join(ROOT, "benchmarks", "meet.py"), "--scenes", "6", "--rules", "1", "2")
    assert "| formation (reference) |" in out and figures["radio"] == "standard"
    rows = figures["rows"]
    assert [(r["rule"], r["plan"]) for r in rows] == [
        (rule, plan) for rule in (1, 2) for plan in ("formation (reference)", "exhaustive grid")
    ]
    for r in rows:
        assert r["F_meet"] >= r["F"] * (1 - 1e-6) and 0 <= r["changed_pct"] <= 100 and r["us_per_scene"] > 0
        assert r["share_of"] == "exhaustive grid"  # no samples: the grid is the yardstick
    # under rule 1 the epoch's end is a meeting too: the formation plan's swarm piles up
    assert rows[0]["F_meet"] > 100 * rows[0]["F"]
