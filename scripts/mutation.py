"""Mutation testing of the core with mutmut: each module against its own test files.

    python scripts/mutation.py                       # every module of MODULES
    python scripts/mutation.py geometry ga cmaes     # some of them
    python scripts/mutation.py --max-children 2 --out results/mutation
    python scripts/mutation.py --report --markdown docs/mutation.md   # the docs' page from the json

For each module the repository is copied into a scratch folder (``--work``; the checkout is never
touched), mutmut 3 mutates that one module and runs only the module's test files on each mutant
(those of its tests that reach the mutated function), and the counts are written to
``<out>/mutation.json`` and ``<out>/mutation.md`` (killed, survived, timeouts, not yet checked,
the score over the checked mutants, the surviving mutants' names, the command and the machine).
The whole core takes hours on 2 cores, so it runs outside CI; ``--minutes`` stops each module
after a budget and a rerun resumes where it stopped. Needs ``pip install mutmut==3.8.1``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import shutil
import signal
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

#: module -> its own test files (the physics, the planners and the environment)
MODULES = {
    "geometry": ["tests/test_geometry.py", "tests/test_three_d.py"],
    "radio": ["tests/test_radio_budget.py", "tests/test_radio_properties.py", "tests/test_large_swarms.py"],
    "antenna": ["tests/test_antenna.py", "tests/test_arrays.py"],
    "jammers": ["tests/test_jammers.py"],
    "epoch": ["tests/test_radio_budget.py", "tests/test_input_checks.py"],
    "ga": ["tests/test_ga.py"],
    "cmaes": ["tests/test_planners.py"],
    "gradient": ["tests/test_planners.py"],
    "exhaustive": ["tests/test_exhaustive.py"],
    "env": ["tests/test_env.py"],
}
#: module -> its file (or a package's files, a mutmut glob) under uavswarm/
SOURCES = {
    "geometry": "physics/geometry/*",
    "radio": "physics/radio/*",
    "antenna": "physics/antenna.py",
    "jammers": "physics/jammers.py",
    "epoch": "problems/epoch.py",
    "ga": "planners/ga.py",
    "cmaes": "planners/cmaes.py",
    "gradient": "planners/gradient.py",
    "exhaustive": "planners/exhaustive.py",
    "env": "learning/env/*",
}
COPY = ("uavswarm", "tests", "conf", "assets", "benchmarks", "pyproject.toml", "train.py", "evaluate.py")
#: mutmut's result words -> our buckets
BUCKETS = {
    "killed": "killed",
    "survived": "survived",
    "timeout": "timeout",
    "suspicious": "timeout",
    "no tests": "untested",
    "skipped": "skipped",
    "segfault": "killed",
    "caught by type check": "killed",
}


def _prepare(work: str, name: str, tests: list[str]) -> None:
    """A scratch copy of the repository in ``work`` with mutmut's configuration for one module
    (made once: a later run resumes in it, mutmut re-testing only mutants it has no result for
    and functions whose source changed; the module's source is refreshed each time)."""
    for item in COPY:
        src = os.path.join(ROOT, item)
        dst = os.path.join(work, item)
        if os.path.isdir(src):
            shutil.copytree(
                src, dst, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info"), dirs_exist_ok=True
            )
        else:
            shutil.copy2(src, dst)
    with open(os.path.join(work, "setup.cfg"), "w") as f:
        f.write(
            "[mutmut]\nsource_paths=uavswarm\n"
            f"only_mutate=uavswarm/{SOURCES[name]}\n"
            "also_copy=conf\n    assets\n    benchmarks\n    train.py\n    evaluate.py\n"
            f"pytest_add_cli_args_test_selection={chr(10).join('    ' + t for t in tests).strip()}\n"
            "pytest_add_cli_args=-p no:cacheprovider\n    -q\n    -x\n"
        )


def run_module(name: str, tests: list[str], max_children: int, work_root: str, minutes: float | None, log) -> dict:
    work = os.path.join(work_root, name)
    os.makedirs(work, exist_ok=True)
    _prepare(work, name, tests)
    env = {**os.environ, "WANDB_MODE": "disabled", "PYTHONPATH": ""}
    mm = [sys.executable, "-m", "mutmut"]
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        [*mm, "run", "--max-children", str(max_children)],
        cwd=work,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    stopped = False
    try:
        out, _ = proc.communicate(timeout=None if minutes is None else 60 * minutes)
    except subprocess.TimeoutExpired:  # the budget is spent: keep what is checked, a rerun goes on
        os.killpg(proc.pid, signal.SIGTERM)
        out, _ = proc.communicate()
        stopped = True
    seconds = time.perf_counter() - t0
    res = subprocess.run([*mm, "results", "--all", "true"], cwd=work, env=env, capture_output=True, text=True)
    counts, survivors = {}, []
    for line in res.stdout.splitlines():
        m = re.match(r"\s*(\S+): (.+)$", line)
        if not m:
            continue
        bucket = BUCKETS.get(m.group(2).strip(), m.group(2).strip())
        counts[bucket] = counts.get(bucket, 0) + 1
        if bucket == "survived":
            survivors.append(m.group(1))
    if not counts:
        log((out or "")[-3000:] + res.stderr[-2000:])
        raise RuntimeError(f"mutmut gave no results for {name} (exit {proc.returncode})")
    tested = counts.get("killed", 0) + counts.get("survived", 0) + counts.get("timeout", 0)
    score = (counts.get("killed", 0) + counts.get("timeout", 0)) / tested if tested else float("nan")
    return {
        "module": name,
        "tests": tests,
        "counts": counts,
        "score": score,
        "seconds": round(seconds, 1),
        "complete": not stopped and "not checked" not in counts,
        "survivors": survivors,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("modules", nargs="*", default=list(MODULES), help=f"some of {list(MODULES)}")
    ap.add_argument("--max-children", type=int, default=2)
    ap.add_argument("--out", default=os.path.join(ROOT, "results", "mutation"))
    ap.add_argument(
        "--work",
        default=os.path.join(ROOT, "results", "mutation", "work"),
        help="the scratch copies, one per module (kept: a rerun resumes there)",
    )
    ap.add_argument(
        "--minutes",
        type=float,
        default=None,
        help="stop each module after this long; what is checked is reported, a rerun goes on",
    )
    ap.add_argument("--report", action="store_true", help="only write mutation.md from <out>/mutation.json")
    ap.add_argument("--markdown", default=None, help="where mutation.md goes (default <out>/mutation.md)")
    args = ap.parse_args(argv)
    md = args.markdown or os.path.join(args.out, "mutation.md")
    if args.report:
        with open(os.path.join(args.out, "mutation.json")) as f:
            write_markdown(json.load(f), md)
        print(f"[mutation] wrote {md}")
        return 0
    bad = [m for m in args.modules if m not in MODULES]
    if bad:
        ap.error(f"unknown module(s) {bad}; expected some of {list(MODULES)}")
    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, "mutation.json")
    report = {
        "command": "python scripts/mutation.py " + " ".join(argv if argv is not None else sys.argv[1:]),
        "machine": f"{platform.node()} ({os.cpu_count()} cores, {platform.processor() or platform.machine()})",
        "modules": {},
    }
    if os.path.exists(path):  # a run of some modules adds to the earlier runs of the others
        with open(path) as f:
            report["modules"] = json.load(f).get("modules", {})
    for name in args.modules:
        print(f"[mutation] {name}: mutating uavswarm/{SOURCES[name]} against {MODULES[name]}", flush=True)
        r = run_module(name, MODULES[name], args.max_children, args.work, args.minutes, print)
        r["command"], r["machine"] = report["command"], report["machine"]
        report["modules"][name] = r
        print(
            f"[mutation] {name}: {r['counts']} -> {100 * r['score']:.1f} % killed in {r['seconds']:.0f} s", flush=True
        )
        with open(path, "w") as f:
            json.dump(report, f, indent=1)
        write_markdown(report, md)
    return 0


def write_markdown(report: dict, path: str) -> None:
    lines = [
        "# Mutation testing",
        "",
        "How many deliberate bugs the tests catch, module by module: written by `scripts/mutation.py`",
        "(mutmut 3.8.1, outside CI: hours on 2 cores) from its `mutation.json`, each module mutated against its",
        "own test files. A module with mutants not yet checked was stopped at its time budget (`--minutes`);",
        "its score is over the checked ones, and a rerun goes on from there.",
        "",
        "| module | mutants | killed | survived | timeout | no test | not yet checked | killed % | minutes |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name, r in report["modules"].items():
        c = r["counts"]
        lines.append(
            f"| {name} | {sum(c.values())} | {c.get('killed', 0)} | {c.get('survived', 0)} | "
            f"{c.get('timeout', 0)} | {c.get('untested', 0)} | {c.get('not checked', 0)} | "
            f"{100 * r['score']:.1f} | {r['seconds'] / 60:.0f} |"
        )
    lines += ["", "Commands and machines:", ""]
    for name, r in report["modules"].items():
        lines.append(
            f"- {name}: `{r.get('command', report['command'])}` on {r.get('machine', report['machine'])}; "
            f"tests {', '.join(r['tests'])}"
        )
    lines += [
        "",
        "killed % = (killed + timeout) / (killed + survived + timeout), over the mutants checked so far.",
        "",
        "Surviving mutants (`mutmut show <name>` in the module's scratch copy shows each):",
        "",
    ]
    for name, r in report["modules"].items():
        if r["survivors"]:
            lines.append(f"- {name}: " + ", ".join(f"`{s}`" for s in r["survivors"]))
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    sys.exit(main())
