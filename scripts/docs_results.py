"""Write docs/results.md and the README's results table from the outputs of the commands that give them.

    python scripts/docs_results.py              # run every command below, then write the pages
    python scripts/docs_results.py --no-run     # write the pages from the outputs already there
    python scripts/docs_results.py --only paper released    # run some of the commands

Each table is read from the ``comparison.csv`` that its ``evaluate.py`` command wrote, each benchmark
from the JSON line it prints; every section names its command, and the page names the machine, the
date and the commit. The paper's published rows come from ``assets/paper_tables.csv`` (the three
comparison tables of Lourenço & Grilo, typed from the paper: source data, not a result of this code).
"""

from __future__ import annotations

import argparse
import csv
import datetime
import glob
import json
import os
import shutil
import subprocess
import sys
import time

from uavswarm.problems.worlds import HELDOUT_SETS
from uavswarm.workflows.learners import DrawnFields
from uavswarm.workflows.registry import ALGORITHMS

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "results", "docs")
PAGE = os.path.join(ROOT, "docs", "results.md")
README = os.path.join(ROOT, "README.md")
PAPER = os.path.join(ROOT, "assets", "paper_tables.csv")
#: wall seconds of each command run now (kept beside the outputs, so --no-run can still say them)
_WALL: dict[str, float] = {}
MARK = ("<!-- results:start (scripts/docs_results.py writes this table) -->", "<!-- results:end -->")

#: name -> (evaluate.py overrides, where its comparison.csv lands under OUT/<name>)
EVALUATIONS = {
    "paper": (["eval.heldout=[near,beyond,drawn]"], "comparison.csv"),
    "released": (
        ["radio=released"],
        "comparison.csv",
    ),
    "world": (["scenario=swarm8_patrol"], "worlds/swarm8_patrol/comparison.csv"),
}
BENCHMARKS = {
    "kernel": ["benchmarks/kernel.py", "--quick", "--no-compile"],
    "env": ["benchmarks/env.py", "--quick"],
    "exhaustive": ["benchmarks/exhaustive.py", "--scenes", "200"],
}
#: how the docs name a row: the registry's labels, and those the registry has no entry for
LABELS = {
    **{name: e.label for name, e in ALGORITHMS.items()},
    "ga": "GA (paper budget)",
    "ppo_timeslot": "PPO (closed loop)",
    "null_to_jammer": "null to jammer",
}


def _label(algo: str) -> str:
    base, _, extra = algo.partition("+")
    return LABELS.get(base, base) + (f" +{extra}" if extra else "")


def _cmd(name: str) -> str:
    overrides = EVALUATIONS[name][0]
    return " ".join(["python evaluate.py", *(f'"{o}"' if "[" in o else o for o in overrides)])


def run_command(args: list[str]) -> str:
    env = dict(os.environ, WANDB_MODE="disabled")
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, *args], cwd=ROOT, env=env, capture_output=True, text=True)
    _WALL[" ".join(args)] = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(args)} exited {proc.returncode}:\n{proc.stderr[-3000:]}")
    return proc.stdout


def run_evaluation(name: str) -> None:
    overrides, _ = EVALUATIONS[name]
    print(f"[results] {_cmd(name)}", flush=True)
    # fresh output and artifacts folders: the stamped wall time is what a new clone pays (data sets,
    # models, every row; evaluate.py would otherwise resume the rows a previous run kept)
    shutil.rmtree(os.path.join(OUT, name), ignore_errors=True)
    art = os.path.join(OUT, name, "artifacts")
    args = ["evaluate.py", *overrides, f"out_dir={os.path.join(OUT, name)}", f"artifacts_dir={art}"]
    run_command(args)
    with open(os.path.join(OUT, name, "wall_s.txt"), "w") as f:
        f.write(f"{_WALL[' '.join(args)]:.0f}\n")
    measure_models(name)


def measure_models(name: str) -> None:
    """Each model file the evaluation ``name`` built (``<OUT>/<name>/artifacts/models/``): its size on
    disk and the seconds to load it (``SwarmRegressor.load``), into ``models.json`` beside its table."""
    from uavswarm.learning.sl import SwarmRegressor

    folder = os.path.join(OUT, name, "artifacts", "models")
    rows = []
    for path in sorted(glob.glob(os.path.join(folder, "*.pkl"))):
        t0 = time.perf_counter()
        SwarmRegressor.load(path)
        rows.append(
            {"file": os.path.basename(path), "bytes": os.path.getsize(path), "load_s": time.perf_counter() - t0}
        )
    with open(os.path.join(OUT, name, "models.json"), "w") as f:
        json.dump(rows, f)


def table_models(name: str) -> list[str]:
    """The models of the evaluation ``name``: size and load time per file, and their total."""
    path = os.path.join(OUT, name, "models.json")
    if not os.path.exists(path):
        return []
    with open(path) as f:
        rows = json.load(f)
    out = ["| model file | MB on disk | load s |", "|---|---:|---:|"]
    for r in rows:
        out.append(f"| `{r['file']}` | {r['bytes'] / 1e6:.1f} | {r['load_s']:.1f} |")
    size, load = sum(r["bytes"] for r in rows) / 1e6, sum(r["load_s"] for r in rows)
    out.append(f"| **all {len(rows)}** | **{size:.0f}** | **{load:.0f}** |")
    return out


def _wall(name: str) -> str:
    """How long the evaluation took when it last ran here, from an empty artifacts folder (as on a
    fresh clone: the shipped assets/ are used, the rest is built)."""
    path = os.path.join(OUT, name, "wall_s.txt")
    if not os.path.exists(path):
        return ""
    with open(path) as f:
        return f" ({int(f.read().strip())} s here)"


def run_benchmark(name: str, command: list[str] | None = None, out: str = OUT) -> None:
    """Run a benchmark (``command``, default ``BENCHMARKS[name]``) and keep the JSON line it prints
    last as ``<out>/bench_<name>.json``."""
    command = command or BENCHMARKS[name]
    print(f"[results] python {' '.join(command)}", flush=True)
    lines = [ln for ln in run_command(command).splitlines() if ln.startswith("{")]
    if not lines:
        raise SystemExit(f"{command[0]} printed no JSON line")
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, f"bench_{name}.json"), "w") as f:
        f.write(lines[-1] + "\n")


def _rows(name: str) -> list[dict] | None:
    path = os.path.join(OUT, name, EVALUATIONS[name][1])
    if not os.path.exists(path):
        return None
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def fmt(v, digits: int = 3) -> str:
    """3 significant digits; 1.23e14 rather than 1.23e+14."""
    x = float(v)
    if x != x:
        return "nan"
    if x != 0 and (abs(x) >= 1e3 or abs(x) < 1e-2):
        mant, exp = f"{x:.{digits - 1}e}".split("e")
        return f"{mant}e{int(exp)}"
    return f"{x:.{digits}g}"


def _heldout_rows(name: str) -> dict[str, list[dict]]:
    """The held-out sets' tables of an evaluation (``<out_dir>/heldout/<set>/comparison.csv``)."""
    out = {}
    for h in HELDOUT_SETS:
        path = os.path.join(OUT, name, "heldout", h, "comparison.csv")
        if os.path.exists(path):
            with open(path, newline="") as f:
                out[h] = list(csv.DictReader(f))
    return out


#: the row every other row of the generalisation table is measured against
REFERENCE_ROW = "cmaes"


def held_n(held: dict[str, list[dict]]) -> str:
    ns = {r["n"] for rows in held.values() for r in rows}
    return "/".join(sorted(ns, key=int))


def _executed(rows: list[dict]) -> list[dict]:
    """The rows an algorithm executes: its ``+repair`` row where it has one (rules 2-3)."""
    names = {r["algorithm"] for r in rows}
    return [r for r in rows if "+" in r["algorithm"] or f"{r['algorithm']}+repair" not in names]


def table_generalisation(test: list[dict], held: dict[str, list[dict]]) -> list[str]:
    """Per rule and executed row: mean F and its ratio to CMA-ES on the same scenes, on the test
    set and on each held-out set; collisions % (the largest over the sets)."""
    sets = {"test": test, **held}
    head = " | ".join(f"{n}: F (x CMA-ES)" for n in sets)
    out = [f"| rule | row | {head} | collisions %, worst set |", "|---:|---|" + "---:|" * len(sets) + "---:|"]
    by = {n: {(r["rule"], r["algorithm"]): r for r in rows} for n, rows in sets.items()}
    for rule in sorted({r["rule"] for r in test}, key=int):
        for row in _executed([r for r in test if r["rule"] == rule]):
            cells, worst = [], 0.0
            for n in sets:
                r, ref = by[n].get((rule, row["algorithm"])), by[n].get((rule, REFERENCE_ROW))
                if r is None:
                    cells.append("-")
                    continue
                ratio = float(r["fitness_mean"]) / float(ref["fitness_mean"]) if ref else float("nan")
                cells.append(f"{fmt(r['fitness_mean'])} ({ratio:.2f})")
                worst = max(worst, float(r["collision_pct"]))
            out.append(f"| {rule} | {_label(row['algorithm'])} | {' | '.join(cells)} | {worst:.1f} |")
    return out


def closest_approach_line(rows: list[dict], name: str = "paper", algo: str = REFERENCE_ROW, rule: int = 2) -> str:
    """How close the pairs of ``algo``'s plans come on the way under ``rule`` (the continuous closest
    approach over the epoch's straight segments, from the run's samples.npz): why regressing its
    rule-2 plans fails (rule 2 checks the epoch's end only)."""
    import numpy as np
    import torch

    from uavswarm.physics.geometry import check_collisions

    path = os.path.join(OUT, name, "samples.npz")
    key = f"{algo}_rule{rule}_trajectories"
    if not os.path.exists(path):
        return ""
    with np.load(path) as z:
        if key not in z.files:
            return ""
        traj = torch.from_numpy(z[key]).double()
    d = check_collisions(traj, 3).min_distance.numpy()  # over the whole epoch
    end = check_collisions(traj, 2).min_distance  # at the epoch's end: rule 2's scope
    q = np.quantile(d, [0.1, 0.5, 0.9])
    return (
        f"Under rule {rule}, which checks the epoch's end only, {_label(algo)}'s plans pass pairs of UAVs "
        f"close on the way: the closest approach of any pair over the epoch is {q[1]:.2g} m in the median "
        f"plan (10 % / 90 %: {q[0]:.2g} / {q[2]:.2g} m), with every pair at least "
        f"{float(end.amin()):.4g} m apart at the end ({len(d):,} test rows, from the run's samples). "
        "A regressor trained on such plans lands metres from them and loses the pass. " + drawn_vs_teacher(rows)
    )


#: the learners fitted on drawn scenes, and their teacher's row (teacher=auto)
DRAWN = ("knn_cont", "rf_cont", "xgb_cont")


def drawn_vs_teacher(rows: list[dict]) -> str:
    """The ``(drawn scenes)`` learners' executed mean F as a share of their teacher's (CMA-ES), per
    rule: with the repair, with their closest passes made exact (their ``+meet`` rows), and as
    the start of the short polish (their ``+polish`` rows); for the last two the time per
    decision beside the teacher's."""
    lines = {"+repair": [], "+meet": [], "+polish": []}
    for rule in ("1", "2", "3"):
        here = [r for r in rows if r["rule"] == rule]
        mine = {r["algorithm"]: float(r["fitness_mean"]) for r in here}
        secs = {r["algorithm"]: float(r["time_per_decision_s"]) for r in here}
        if REFERENCE_ROW not in mine:
            continue
        for tail, out in lines.items():
            got = [a + tail for a in DRAWN if a + tail in mine]
            if not got:
                continue
            r = [mine[a] / mine[REFERENCE_ROW] for a in got]
            part = f"rule {rule}: {min(r):.3f} to {max(r):.3f}"
            if tail != "+repair":
                t = [secs[a] for a in got]
                part += (
                    f" in {fmt(min(t), 2)}-{fmt(max(t), 2)} s per decision (CMA-ES: {fmt(secs[REFERENCE_ROW], 2)} s)"
                )
            out.append(part)
    out = []
    if lines["+repair"]:
        out.append(
            "With the repair, the learners fitted on drawn scenes reach, as a share of their teacher's mean F on "
            "the test set, " + "; ".join(lines["+repair"]) + " (target: 0.5)."
        )
    if lines["+meet"]:
        out.append(
            "With their closest passes made exact (`+meet`: per group of UAVs, the timeslot where the learner's "
            "paths are closest becomes a meeting, and the swarm's pass a line whose every pair keeps the rule at "
            "the finals; the best of the plan and these by CMA-ES's score; it searches "
            "nothing, `python benchmarks/meet.py` decodes every row, the formation plan included), they reach "
            + "; ".join(lines["+meet"])
            + "."
        )
    if lines["+polish"]:
        out.append(
            "As the start of a CMA-ES (`+polish`: "
            + ", ".join(f"rule {r}: {DrawnFields().polish_for(r)[0]:,}" for r in (1, 2, 3))
            + " evaluations per scene from the learner's `+meet` plan under rules 1-2, its `+repair` plan under "
            "rule 3, through CMA-ES's repair), they reach " + "; ".join(lines["+polish"]) + "."
        )
    return " ".join(out)


#: the rows that plan every scene anew (the learned rows are the others)
PLANNER_ROWS = ("ga", "cmaes", "best", "exhaustive", "gradient", "random", "null_to_jammer")


def holds_up_line(test: list[dict], held: dict[str, list[dict]], share: float = 0.5) -> str:
    """Per rule, the learned rows (learners and PPO, as executed) that keep at least ``share`` of
    CMA-ES's mean F on every held-out set, and the smallest such share."""
    by = {n: {(r["rule"], r["algorithm"]): float(r["fitness_mean"]) for r in rows} for n, rows in held.items()}
    parts = []
    for rule in sorted({r["rule"] for r in test}, key=int):
        keep = []
        for row in _executed([r for r in test if r["rule"] == rule]):
            if row["algorithm"].split("+")[0] in PLANNER_ROWS:
                continue
            ratios = [
                by[n][(rule, row["algorithm"])] / by[n][(rule, REFERENCE_ROW)]
                for n in held
                if (rule, row["algorithm"]) in by[n] and (rule, REFERENCE_ROW) in by[n]
            ]
            if len(ratios) == len(held) and min(ratios) >= share:
                keep.append(f"{_label(row['algorithm'])} ({min(ratios):.2f})")
        parts.append(f"rule {rule}: {', '.join(keep) if keep else 'none'}")
    return (
        f"Learned rows that keep at least {share:g} x CMA-ES's mean F on every held-out set (the smallest "
        "ratio in brackets): " + "; ".join(parts) + "."
    )


def table_full(rows: list[dict]) -> list[str]:
    out = [
        "| rule | algorithm | F | C_avg (bit/s) | C_min (bit/s) | collisions % | s / decision | MED m "
        "| x best known | within 5 % of it |",
        "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        ratio, near = r.get("best_known_ratio", "nan"), r.get("within_5pct_best", "nan")
        out.append(
            f"| {r['rule']} | {_label(r['algorithm'])} | {fmt(r['fitness_mean'])} | {fmt(r['c_avg_mean'])} | "
            f"{fmt(r['c_min_mean'])} | {float(r['collision_pct']):.1f} | {fmt(r['time_per_decision_s'], 2)} | "
            f"{float(r['med_m']):.1f} | {'-' if float(ratio) != float(ratio) else f'{float(ratio):.3f}'} | "
            f"{'-' if float(near) != float(near) else f'{float(near):.0f} %'} |"
        )
    return out


def _workers_note(name: str) -> str:
    """How the evaluation ``name`` ran its units, from its log: side by side in worker processes
    (``eval.jobs``), whose units' times then add up to more than the run's wall time."""
    import re

    path = os.path.join(OUT, name, "evaluate.log")
    if not os.path.exists(path):
        return ""
    with open(path) as f:
        m = re.search(r"\] (\d+) units in (\d+) worker processes", f.read())
    if m is None:
        return ""
    return (
        f". Its {m.group(1)} units ran side by side in {m.group(2)} worker processes (`eval.jobs`, one unit each "
        "at a time, the costliest first, each on its share of the cores; the units that share an artefact after "
        "the one that builds it), so the units' total exceeds the run's wall time"
    )


def table_timing(name: str) -> list[str]:
    """Where an evaluation's time went: each (rule, algorithm) unit's wall seconds from its
    ``timing.csv`` (what the unit built included: test sets, data sets, models, policies), an
    algorithm a row and a rule a column, the largest first."""
    path = os.path.join(OUT, name, "timing.csv")
    if not os.path.exists(path):
        return []
    with open(path) as f:
        units = [r for r in csv.DictReader(f) if r["algorithm"] != "total" and r["wall_s"]]
    rules = sorted({int(r["rule"]) for r in units})
    wall = {(r["algorithm"], int(r["rule"])): float(r["wall_s"]) for r in units}
    algos = sorted({a for a, _ in wall}, key=lambda a: -sum(wall.get((a, ru), 0.0) for ru in rules))
    out = [
        "| unit (what it built included) | " + " | ".join(f"rule {ru} s" for ru in rules) + " | all rules s |",
        "|---|" + "---:|" * (len(rules) + 1),
    ]
    for a in algos:
        cells = [f"{wall[(a, ru)]:.0f}" if (a, ru) in wall else "-" for ru in rules]
        out.append(f"| {_label(a)} | " + " | ".join(cells) + f" | {sum(wall.get((a, ru), 0.0) for ru in rules):.0f} |")
    per_rule = [sum(v for (_, ru), v in wall.items() if ru == rule) for rule in rules]
    out.append("| **total** | " + " | ".join(f"**{v:.0f}**" for v in per_rule) + f" | **{sum(per_rule):.0f}** |")
    return out


def _paper() -> dict[tuple[int, str], dict]:
    with open(PAPER, newline="") as f:
        return {(int(r["rule"]), r["algorithm"]): r for r in csv.DictReader(f) if not r["rule"].startswith("#")}


def table_beside_paper(ours_standard: list[dict] | None, ours_released: list[dict] | None) -> list[str]:
    """Per rule: the paper's published rows, ours under the released link budget (what the paper ran),
    and the best of ours under the standard preset (the paper's equations)."""
    paper = _paper()
    rel = {(int(r["rule"]), r["algorithm"]): r for r in ours_released or []}
    std = {(int(r["rule"]), r["algorithm"]): r for r in ours_standard or []}
    out = [
        "| rule | row | paper F | ours F, `radio=released` | ours F, standard | collisions %: paper / ours (std) |",
        "|---:|---|---:|---:|---:|---|",
    ]
    for rule in (1, 2, 3):
        shown = []
        for algo, paper_name, ours_name in (
            ("ga", "GA", "ga"),
            ("knn", "KNN", "knn+repair"),
            ("rf", "RF", "rf+repair"),
            ("ppo", "RL", "ppo+repair"),
            ("random", "Random", "random"),
        ):
            p = paper.get((rule, paper_name))
            r = rel.get((rule, ours_name)) or rel.get((rule, algo))
            s = std.get((rule, ours_name)) or std.get((rule, algo))
            if p is None and s is None:
                continue
            if s is not None:
                shown.append(s)
            pc = p["collision_pct"] if p and p["collision_pct"] else "-"
            label = _label(s["algorithm"]) if s else _label(algo)
            out.append(
                f"| {rule} | {label} | {fmt(p['fitness']) if p else '-'} | {fmt(r['fitness_mean']) if r else '-'} | "
                f"{fmt(s['fitness_mean']) if s else '-'} | {pc} / {float(s['collision_pct']):.1f} |"
                if s
                else f"| {rule} | {label} | {fmt(p['fitness'])} | - | - | {pc} / - |"
            )
        # our best collision-free row, where the rows above do not show it already
        feasible = [row for (ru, _), row in std.items() if ru == rule and float(row["collision_pct"]) == 0.0]
        best = max(feasible, key=lambda row: float(row["fitness_mean"]), default=None)
        shown_free = [float(row["fitness_mean"]) for row in shown if float(row["collision_pct"]) == 0.0]
        if best is not None and float(best["fitness_mean"]) > max(shown_free, default=0.0):
            r = rel.get((rule, best["algorithm"]))
            out.append(
                f"| {rule} | {_label(best['algorithm'])} (our best) | - | {fmt(r['fitness_mean']) if r else '-'} | "
                f"{fmt(best['fitness_mean'])} | - / {float(best['collision_pct']):.1f} |"
            )
    return out


def machine() -> str:
    from uavswarm._machine import describe

    return describe()


def commit() -> str:
    try:
        return subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True, check=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def bench(name: str, out: str = OUT):
    """The JSON line a benchmark printed (:func:`run_benchmark`), or None when it has not run."""
    path = os.path.join(out, f"bench_{name}.json")
    if not os.path.exists(path):
        return None
    with open(path) as f:
        return json.load(f)


def _bench_lines() -> list[str]:
    """The benchmarks' JSON lines as tables: throughput and the ratio against the reference
    implementation timed in the same run."""
    out = []
    k = bench("kernel")
    if k:
        ref = k["reference_evals_per_s"]
        out += [
            f"**Radio kernel** (`python {' '.join(BENCHMARKS['kernel'])}`; {k['machine']}): swarm-timeslot "
            f"evaluations per second (N = 4, {k['links']} links, {k['dtype']}, {k['preset']} preset), against the "
            f"plain per-sample Python reference timed in the same run ({fmt(ref)} evaluations/s). " + made("kernel"),
            "",
            "| batch | evaluations/s | x reference | differentiable (forward + backward)/s |",
            "|---:|---:|---:|---:|",
        ]
        for key, rate in k["rates"].items():
            dev, _, batch = key.partition("_")
            if batch.isdigit():
                grad = k["rates"].get(f"{dev}_grad_{batch}")
                out.append(
                    f"| {int(batch):,} ({dev}) | {fmt(rate)} | {rate / ref:.0f} | {fmt(grad) if grad else '-'} |"
                )
        out.append("")
    e = bench("env")
    if e:
        ref = e["reference_steps_per_s"]
        out += [
            f"**Environment** (`python {' '.join(BENCHMARKS['env'])}`; {e['machine']}, {e['threads']} threads): "
            "epoch-mode steps per second through rsl-rl's `VecEnv.step` (reset and next observation included), "
            f"against the same step per environment in plain Python ({fmt(ref)} steps/s). " + made("env"),
            "",
            "| environments | steps/s | x reference |",
            "|---:|---:|---:|",
        ]
        for key, rate in e["env_steps_per_s"].items():
            dev, _, n = key.partition("_")
            out.append(f"| {int(n):,} ({dev}) | {fmt(rate)} | {rate / ref:.1f} |")
        for key, rate in e.get("ppo_steps_per_s", {}).items():
            dev, _, n = key.partition("_")
            out.append(f"| PPO with learning, {int(n):,} ({dev}) | {fmt(rate)} | - |")
        out.append("")
    x = bench("exhaustive")
    if x:
        out += [
            f"**Exhaustive search** (`python {' '.join(BENCHMARKS['exhaustive'])}`; {x['machine']}): the branch "
            f"and bound against scoring every one of the 65,536 plans through the same tables, on {x['scenes']} "
            "distinct scenes of the discrete data set per row; `scored` is the share of plans the search scores "
            "exactly, `data set` the time of the 12,740 distinct scenes of one discrete data set at its rate, "
            "`same plans` whether both found the same plan for every scene. " + made("exhaustive"),
            "",
            "| preset | rule | search scenes/s | every plan scenes/s | x | scored % | data set | same plans |",
            "|---|---:|---:|---:|---:|---:|---:|---|",
        ]
        for r in x["rows"]:
            out.append(
                f"| {r['preset']} | {r['rule']} | {r['search_scenes_per_s']:.0f} | {r['reference_scenes_per_s']:.1f} | "
                f"{r['speedup']:.0f} | {r['scored_pct']:.2f} | {r['data_set_s']:.0f} s | "
                f"{'yes' if r['same_plans'] else 'NO'} |"
            )
        out.append("")
    return out


def stamp(name: str, out: str = OUT) -> None:
    """Record when, at which commit and where the output of ``name`` was made (for :func:`made`)."""
    os.makedirs(os.path.join(out, "made"), exist_ok=True)
    with open(os.path.join(out, "made", f"{name}.json"), "w") as f:
        json.dump({"date": datetime.date.today().isoformat(), "commit": commit(), "machine": machine()}, f)


def made(name: str, out: str = OUT) -> str:
    """When, at which commit and where the output of ``name`` was made."""
    path = os.path.join(out, "made", f"{name}.json")
    if not os.path.exists(path):
        return "Made at an unrecorded commit."
    with open(path) as f:
        m = json.load(f)
    return f"Made on {m['date']} at commit `{m['commit']}` on {m['machine']}."


def write_pages() -> None:
    paper_rows, released, world = _rows("paper"), _rows("released"), _rows("world")
    stamp = (
        "Written by `python scripts/docs_results.py`; each section says when, at which commit and on which "
        "machine its command ran."
    )
    lines = [
        "# Results",
        "",
        stamp,
        "",
        "Every table below is read from the output of the command above it; rerun the script after a change "
        "that moves a number.",
        "",
    ]
    if paper_rows:
        lines += [
            "## The paper's protocol",
            "",
            f"`{_cmd('paper')}`{_wall('paper')}: every algorithm on the authors' 100 test scenes x 24 UAV orderings "
            "(2,400 rows per rule), standard preset (the paper's equations). F is the mean fitness "
            "C_avg * C_min; collisions % the share of plans that break the rule or the speed limit; MED the "
            "mean distance of the finals to the GA's; `+repair` rows go through the collision repair; `x best "
            "known` the mean of F / F_best, F_best the best plan any planner found for the scene "
            "(`assets/best_known.csv`, filled by `python scripts/best_known.py`: plans that fly straight to "
            "their finals, so `best + waypoints`, whose paths bend at every timeslot, can pass 1), and "
            "`within 5 % of it` the share of rows with a feasible plan at least 0.95 F_best. " + made("paper"),
            "",
            *table_full(paper_rows),
            "",
        ]
        if os.path.exists(os.path.join(OUT, "paper", "trajectories_rule2.png")):
            shutil.copyfile(
                os.path.join(OUT, "paper", "trajectories_rule2.png"),
                os.path.join(ROOT, "docs", "figures", "trajectories_rule2.png"),
            )
            lines += ["![one test scene under rule 2, every algorithm](figures/trajectories_rule2.png)", ""]
    held = _heldout_rows("paper")
    if paper_rows and held:
        lines += [
            "## Generalisation: scenes outside the training distribution",
            "",
            f"The same command's held-out sets (`eval.heldout`, {held_n(held)} scenes each, drawn with "
            "their own seed; tables in `results/heldout/<set>/`): "
            + "; ".join(f"`{n}`: {HELDOUT_SETS[n]}" for n in held)
            + ". The learners and PPO were fitted on the jammer line at 500 m with x in [0, 120] m (the "
            "paper's discrete data sets also on the start grid, the `(drawn scenes)` rows on drawn starts). "
            "Each cell is the mean F and, in brackets, its ratio to CMA-ES's on the same scenes (CMA-ES "
            "plans every scene anew, so it is the yardstick that moves with the scenes); rows are what each "
            "algorithm executes (the `+repair` rows under rules 2-3). " + made("paper"),
            "",
            *table_generalisation(paper_rows, held),
            "",
            holds_up_line(paper_rows, held),
            "",
            closest_approach_line(paper_rows),
            "",
        ]
    if paper_rows or released:
        lines += [
            "## Beside the paper's published rows",
            "",
            "The paper's numbers (its Tables of the algorithm comparison) come from the authors' released "
            f"code, whose link budget `radio=released` reproduces: `{_cmd('released')}` gives the "
            "`radio=released` column. The standard column is the table above (the learners' and PPO's "
            "`+repair` rows, which are what they execute). " + made("released"),
            "",
            *table_beside_paper(paper_rows, released),
            "",
        ]
    if released:
        lines += [
            "## Every row under the released link budget",
            "",
            f"`{_cmd('released')}`{_wall('released')}: the same 2,400 rows per rule under the released "
            "code's link budget, every algorithm trained anew for it. `x best known` is the mean of F / F_best "
            "over the rows, F_best the best "
            "plan any planner found for the scene (`assets/best_known.csv`, `python scripts/best_known.py`); "
            "`within 5 % of it` the share of rows with a feasible plan at least 0.95 F_best. The table keeps "
            "the lower of a plan's float32 and float64 scores (`scripts/best_known.py`); plans that pile the "
            "UAVs on one point can score far apart in the two under this link budget, whose distance has no "
            "floor (MODEL.md 1(d)), so float32 rows can exceed it (ratios above 1). " + made("released"),
            "",
            *table_full(released),
            "",
        ]
        timing = table_timing("released")
        if timing:
            lines += [
                "### What a changed model costs",
                "",
                "Any radio, antenna or geometry other than the default's changes every artefact's fingerprint, so "
                f"`{_cmd('released')}` above builds everything before its table, from an empty `artifacts_dir` "
                "as on a fresh clone: the test sets, the discrete data sets (the exhaustive teacher's of rules 1 "
                "and 3, the GA's of rule 2), the drawn scenes of the `(drawn scenes)` learners, every model and "
                f"a stand-in PPO{_wall('released')}. Each unit's wall time, from the run's `timing.csv`; what several "
                "rows share is paid by the first that needs it (the rule's discrete data set by KNN, the drawn "
                "scenes by KNN (drawn scenes), a rule's test set by its first unit)" + _workers_note("released") + ":",
                "",
                *timing,
                "",
            ]
        models = table_models("released")
        if models:
            lines += [
                "The models that run built, each with its size on disk and the time to load it here "
                "(`SwarmRegressor.load`; saved forests keep what prediction reads only, see "
                "[Data sets and learners](learning.md)):",
                "",
                *models,
                "",
            ]
    if world:
        lines += [
            "## A world beyond the paper",
            "",
            f"`{_cmd('world')}`{_wall('world')}: 8 UAVs, one jammer patrolling 250 m north of the corridor. "
            + made("world"),
            "",
            *table_full(world),
            "",
        ]
    bench_md = _bench_lines()
    if bench_md:
        lines += ["## Benchmarks", "", *bench_md]
    with open(PAGE, "w") as f:
        f.write("\n".join(lines).rstrip() + "\n")
    print(f"[results] wrote {os.path.relpath(PAGE, ROOT)}")
    if paper_rows:
        with open(README) as f:
            text = f.read()
        if MARK[0] in text and MARK[1] in text:
            head, rest = text.split(MARK[0], 1)
            _, tail = rest.split(MARK[1], 1)
            body = [
                f"From `{_cmd('paper')}` and `{_cmd('released')}`. {made('paper')}",
                "",
                *table_beside_paper(paper_rows, released),
            ]
            with open(README, "w") as f:
                f.write(head + MARK[0] + "\n" + "\n".join(body) + "\n" + MARK[1] + tail)
            print("[results] wrote the README's table")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--no-run", action="store_true", help="write the pages from the outputs already there")
    p.add_argument("--only", nargs="+", choices=[*EVALUATIONS, *BENCHMARKS], help="run only these commands")
    args = p.parse_args(argv)
    if not args.no_run:
        for name in args.only or [*EVALUATIONS, *BENCHMARKS]:
            (run_evaluation if name in EVALUATIONS else run_benchmark)(name)
            stamp(name)
    write_pages()
    return 0


if __name__ == "__main__":
    sys.exit(main())
