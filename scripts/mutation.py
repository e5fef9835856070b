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
import math
import os
import platform
import random
import re
import shutil
import signal
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

#: module -> its own test files (the physics, the planners, the problem and the environment)
MODULES = {
    "geometry": ["tests/test_geometry.py", "tests/test_three_d.py", "tests/test_input_checks.py"],
    "radio": [
        "tests/test_radio_budget.py",
        "tests/test_radio_properties.py",
        "tests/test_large_swarms.py",
        "tests/test_errors.py",
        "tests/test_three_d.py",  # the kernel's 3-D paths
        "tests/test_arrays.py",  # the array kernel
    ],
    "antenna": ["tests/test_antenna.py", "tests/test_arrays.py"],
    "jammers": ["tests/test_jammers.py"],
    "epoch": [
        "tests/test_radio_budget.py",
        "tests/test_input_checks.py",
        "tests/test_jammers.py",  # the scorer per timeslot, moving jammers
        "tests/test_three_d.py",
        "tests/test_worlds.py",  # optimised nulls, the worlds' problems
    ],
    "ga": ["tests/test_ga.py"],
    "cmaes": ["tests/test_planners.py"],
    "gradient": ["tests/test_planners.py"],
    "exhaustive": ["tests/test_exhaustive.py"],
    "planning": ["tests/test_planners.py", "tests/test_ga.py", "tests/test_exhaustive.py"],
    "env": ["tests/test_env.py", "tests/test_env_worlds.py"],
}
#: module -> its files under uavswarm/ (mutmut globs)
SOURCES = {
    "geometry": ["physics/geometry/*"],
    "radio": ["physics/radio/*"],
    "antenna": ["physics/antenna.py"],
    "jammers": ["physics/jammers.py"],
    "epoch": ["problems/epoch.py"],
    "ga": ["planners/ga.py"],
    "cmaes": ["planners/cmaes.py"],
    "gradient": ["planners/gradient.py"],
    "exhaustive": ["planners/exhaustive.py"],
    "planning": ["planners/optimize.py", "planners/scenarios.py", "planners/solution.py"],
    "env": ["learning/env/*"],
}
#: the layers the target (90 % killed) is stated for, and their modules
LAYERS = {
    "physics": ("geometry", "radio", "antenna", "jammers"),
    "planners": ("ga", "cmaes", "gradient", "exhaustive", "planning"),
}
#: one thread per test process: mutmut's timeout is in CPU seconds, which a multi-threaded test
#: spends faster than wall seconds (the forked workers each took 2 threads, and surviving
#: mutants that ran all their tests were cut as timeouts)
ONE_THREAD = {"UAVSWARM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
#: mutmut's timeout_multiplier: a mutant's tests get (clean time + 1 s) x 2 x this many CPU seconds
TIMEOUT_MULTIPLIER = 4.0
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
    cfg_path = os.path.join(work, "setup.cfg")
    timeout = TIMEOUT_MULTIPLIER
    if os.path.exists(cfg_path):  # a scratch copy keeps the timeout it was made with (a change resets mutmut)
        with open(cfg_path) as f:
            m = re.search(r"^timeout_multiplier=(\S+)$", f.read(), re.M)
        timeout = float(m.group(1)) if m else None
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
            "only_mutate=" + "\n    ".join(f"uavswarm/{src}" for src in SOURCES[name]) + "\n"
            "also_copy=conf\n    assets\n    benchmarks\n    train.py\n    evaluate.py\n"
            f"pytest_add_cli_args_test_selection={chr(10).join('    ' + t for t in tests).strip()}\n"
            "pytest_add_cli_args=-p no:cacheprovider\n    -q\n    -x\n"
            # a mutant whose tests run past TIMEOUT_MULTIPLIER x their clean time counts as killed
            # (mutmut's default, 15, spends minutes of a 2-core machine on each such mutant)
             + (f"timeout_multiplier={timeout}\n" if timeout is not None else "")
        )


def _population(work: str) -> dict[str, int | None]:
    """Every mutant mutmut generated in ``work``, with its exit code so far (None: not checked)."""
    found: dict[str, int | None] = {}
    for root, _, files in os.walk(os.path.join(work, "mutants")):
        for f in files:
            if f.endswith(".meta"):
                with open(os.path.join(root, f)) as fh:
                    found.update(json.load(fh)["exit_code_by_key"])
    return dict(sorted(found.items()))


def _results(mm: list[str], work: str, env: dict) -> dict[str, str]:
    """mutant -> our bucket, from ``mutmut results``."""
    res = subprocess.run([*mm, "results", "--all", "true"], cwd=work, env=env, capture_output=True, text=True)
    out = {}
    for line in res.stdout.splitlines():
        m = re.match(r"\s*(\S+): (.+)$", line)
        if m:
            out[m.group(1)] = BUCKETS.get(m.group(2).strip(), m.group(2).strip())
    return out


def sample_of(population: list[str], size: int, seed: int, name: str) -> list[str]:
    """The module's sample: ``size`` mutants drawn without replacement by a generator seeded with
    the seed and the module's name (all of them when size is 0 or at least the population)."""
    if not size or size >= len(population):
        return sorted(population)
    return sorted(random.Random(f"{seed}:{name}").sample(sorted(population), size))


def run_module(
    name: str,
    tests: list[str],
    max_children: int,
    work_root: str,
    minutes: float | None,
    log,
    sample: int = 0,
    seed: int = 0,
    recheck: bool = False,
) -> dict:
    """Mutate one module and test its mutants (a seeded random ``sample`` of them, or all with 0)
    within ``minutes``. ``recheck``: test again the sampled mutants that survived (after new tests)."""
    work = os.path.join(work_root, name)
    os.makedirs(work, exist_ok=True)
    _prepare(work, name, tests)
    env = {**os.environ, **ONE_THREAD, "WANDB_MODE": "disabled", "PYTHONPATH": ""}
    mm = [sys.executable, "-m", "mutmut"]
    t0 = time.perf_counter()
    # generate the mutants and the per-test statistics: a run filtered to no mutant stops right after
    gen = subprocess.run(
        [*mm, "run", "--max-children", str(max_children), "__no_such_mutant__"],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
    )
    population = _population(work)
    if not population:
        log((gen.stdout or "")[-3000:] + (gen.stderr or "")[-2000:])
        raise RuntimeError(f"mutmut generated no mutants for {name} (exit {gen.returncode})")
    chosen = sample_of(list(population), sample, seed, name)
    before = _results(mm, work, env)
    redo = {"survived", "untested"} if recheck else set()
    pending = [m for m in chosen if population[m] is None or before.get(m) in redo]
    stopped = False
    if pending:
        log(f"[mutation] {name}: {len(pending)} of {len(chosen)} sampled mutants to test ({len(population)} in all)")
        proc = subprocess.Popen(
            [*mm, "run", "--max-children", str(max_children), *pending],
            cwd=work,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )
        try:
            out, _ = proc.communicate(timeout=None if minutes is None else 60 * minutes)
        except subprocess.TimeoutExpired:  # the budget is spent: keep what is checked, a rerun goes on
            os.killpg(proc.pid, signal.SIGTERM)
            out, _ = proc.communicate()
            stopped = True
        if proc.returncode not in (0, None) and not stopped:
            log((out or "")[-3000:])
    seconds = time.perf_counter() - t0
    results = _results(mm, work, env)
    counts: dict[str, int] = {}
    survivors = []
    for m in chosen:
        bucket = results.get(m, "not checked")
        counts[bucket] = counts.get(bucket, 0) + 1
        if bucket in ("survived", "untested"):
            survivors.append(m)
    cpu_equivalent = [m for m in survivors if _device_only(_diff(mm, work, env, m))]
    return {
        "module": name,
        "sources": SOURCES[name],
        "cpu_equivalent": cpu_equivalent,
        "tests": tests,
        "population": len(population),
        "sampled": len(chosen),
        "seed": seed,
        "counts": counts,
        "score": _score(counts),
        "seconds": round(seconds, 1),
        "complete": not stopped and "not checked" not in counts,
        "survivors": survivors,
    }


def _diff(mm: list[str], work: str, env: dict, mutant: str) -> tuple[list[str], list[str]]:
    """The removed and added source lines of a mutant (``mutmut show``)."""
    out = subprocess.run([*mm, "show", mutant], cwd=work, env=env, capture_output=True, text=True).stdout
    lines = out.splitlines()
    minus = [ln[1:] for ln in lines if ln.startswith("-") and not ln.startswith("---")]
    plus = [ln[1:] for ln in lines if ln.startswith("+") and not ln.startswith("+++")]
    return minus, plus


def _device_only(diff: tuple[list[str], list[str]]) -> bool:
    """Whether a mutant only changes or drops a ``device=`` argument: the same program on a machine
    with one device, the CPU (such mutants need a GPU test to be killed)."""

    def norm(lines):
        text = " ".join(lines)
        text = re.sub(r",?\s*device=[\w.]+", "", text)
        return re.sub(r"\s+", "", text).replace(",)", ")")

    minus, plus = diff
    return bool(minus) and norm(minus) == norm(plus)


def _score(counts: dict) -> float:
    """Killed share of the checked mutants; a timeout is a kill, a mutant no test reaches is not."""
    killed = counts.get("killed", 0) + counts.get("timeout", 0)
    checked = killed + counts.get("survived", 0) + counts.get("untested", 0)
    return killed / checked if checked else float("nan")


def wilson(k: float, n: float, z: float = 1.96) -> tuple[float, float]:
    """The 95 % Wilson interval of a proportion k / n."""
    if n == 0:
        return float("nan"), float("nan")
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return c - h, c + h


def _lost(r: dict) -> int:
    """Not-killed mutants when every timeout counts as a survivor (the "untested" bucket carries them)."""
    c = r["counts"]
    return c.get("untested", 0) + c.get("timeout", 0)


def cpu_counts(r: dict) -> dict:
    """A module's counts without its surviving mutants that only change a ``device=`` argument
    (the same program on a CPU-only machine: equivalent there)."""
    c = dict(r["counts"])
    c["survived"] = c.get("survived", 0) - len([m for m in r.get("cpu_equivalent", []) if m in r["survivors"]])
    return c


def layer_estimate(modules: dict[str, dict], names, cpu: bool = False) -> dict | None:
    """The killed share of a layer's whole mutant population, estimated from its modules' samples
    (stratified: each module weighs by its population; the variance with the finite-population
    correction, a normal 95 % interval). None if a module of the layer has no result."""
    rs = [modules.get(n) for n in names]
    if any(r is None for r in rs):
        return None
    total = sum(r["population"] for r in rs)
    est = var = 0.0
    for r in rs:
        c = cpu_counts(r) if cpu else r["counts"]
        n = c.get("killed", 0) + c.get("timeout", 0) + c.get("survived", 0) + c.get("untested", 0)
        w = r["population"] / total
        p = _score(c)
        est += w * p
        if n > 1:
            fpc = (r["population"] - n) / max(1, r["population"] - 1)
            var += w * w * p * (1 - p) / (n - 1) * fpc
    h = 1.96 * math.sqrt(var)
    return {"mutants": total, "estimate": est, "low": est - h, "high": min(1.0, est + h)}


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
    ap.add_argument(
        "--sample",
        type=int,
        default=0,
        help="test a seeded random sample of this many mutants per module (0: all of them)",
    )
    ap.add_argument("--seed", type=int, default=0, help="the sample's seed")
    ap.add_argument("--recheck", action="store_true", help="test the sampled survivors again (after new tests)")
    ap.add_argument("--report", action="store_true", help="only write mutation.md from <out>/mutation.json")
    ap.add_argument("--markdown", default=None, help="where mutation.md goes (default <out>/mutation.md)")
    args = ap.parse_args(argv)
    md = args.markdown or os.path.join(args.out, "mutation.md")
    if args.report:
        path = os.path.join(args.out, "mutation.json")
        with open(path) as f:
            report = json.load(f)
        env = {**os.environ, "WANDB_MODE": "disabled", "PYTHONPATH": ""}
        for name, r in report["modules"].items():  # results of an older script: classify the survivors here
            work = os.path.join(args.work, name)
            if "cpu_equivalent" not in r and os.path.isdir(work):
                mm = [sys.executable, "-m", "mutmut"]
                r["cpu_equivalent"] = [m for m in r["survivors"] if _device_only(_diff(mm, work, env, m))]
        with open(path, "w") as f:
            json.dump(report, f, indent=1)
        write_markdown(report, md)
        print(f"[mutation] wrote {md}")
        return 0
    bad = [m for m in args.modules if m not in MODULES]
    if bad:
        ap.error(f"unknown module(s) {bad}; expected some of {list(MODULES)}")
    if args.sample < 0 or args.max_children < 1:
        ap.error(f"--sample must be >= 0 and --max-children >= 1, got {args.sample} and {args.max_children}")
    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, "mutation.json")
    report = {
        "command": "python scripts/mutation.py " + " ".join(argv if argv is not None else sys.argv[1:]),
        "machine": f"{platform.node()} ({os.cpu_count()} cores, {platform.processor() or platform.machine()})",
        "modules": {},
    }
    if os.path.exists(path):  # a run of some modules adds to the earlier runs of the others
        with open(path) as f:
            report["modules"] = {k: v for k, v in json.load(f).get("modules", {}).items() if k in MODULES}
    for name in args.modules:
        print(f"[mutation] {name}: mutating {SOURCES[name]} against {MODULES[name]}", flush=True)
        r = run_module(
            name,
            MODULES[name],
            args.max_children,
            args.work,
            args.minutes,
            print,
            sample=args.sample,
            seed=args.seed,
            recheck=args.recheck,
        )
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
    mods = report["modules"]
    lines = [
        "# Mutation testing",
        "",
        "How many deliberate bugs the tests catch: written by `scripts/mutation.py` (mutmut 3.8.1, outside",
        "CI) from its `mutation.json`. Each module is mutated on its own and tested against its own test files",
        "(mutmut runs, for each mutant, those of the files' tests that reach the mutated function). Testing",
        "every mutant of the core takes many hours on 2 cores, so each module tests a seeded random sample",
        "of its mutants (`--sample`); the killed share of the sample estimates the module's, and the",
        "layers' figures weigh each module by its number of mutants.",
        "",
        "killed % = (killed + timeout) / (killed + timeout + survived + no test), over the sampled mutants",
        "checked: a mutant that no test of the module reaches counts as surviving; a timeout is a mutant",
        f"whose tests ran past {TIMEOUT_MULTIPLIER:g} x 2 x (their clean time + 1 s) of CPU (mutmut's",
        "timeout_multiplier), each test process on one thread (a multi-threaded one spends CPU seconds",
        "faster than wall seconds: runs before that setting cut surviving mutants as timeouts, and",
        "counted them killed).",
        "",
        "The second estimate leaves out the surviving mutants that only change or drop a `device=`",
        "argument: on this CPU-only machine they are the same program (a GPU test would kill them).",
        "",
        "The column of timeouts as survivors gives a lower bound. Read it for env and epoch, whose",
        "tests are slow or were re-tested: on env's recheck, survivors that only change a `device=`",
        "argument (the same program on a CPU) came back as timeouts.",
        "",
        "| layer | mutants | killed % (estimate) | 95 % interval | killed %, device-only mutants left out "
        "| 95 % interval | killed %, timeouts as survivors |",
        "|---|---:|---:|---|---:|---|---:|",
    ]
    for layer, names in LAYERS.items():
        e, ec = layer_estimate(mods, names), layer_estimate(mods, names, cpu=True)
        if e is None:
            missing = [n for n in names if n not in mods]
            lines.append(f"| {layer} | - | - | not yet run: {', '.join(missing)} | - | - | - |")
        else:
            lb = sum(
                mods[n]["population"] * _score({**mods[n]["counts"], "timeout": 0, "untested": _lost(mods[n])})
                for n in names
            ) / sum(mods[n]["population"] for n in names)
            lines.append(
                f"| {layer} | {e['mutants']} | {100 * e['estimate']:.1f} | "
                f"{100 * e['low']:.1f} - {100 * e['high']:.1f} | {100 * ec['estimate']:.1f} | "
                f"{100 * ec['low']:.1f} - {100 * ec['high']:.1f} | {100 * lb:.1f} |"
            )
    lines += [
        "",
        "| module | mutants | sampled | killed | timeout | survived | no test | not yet checked | killed % "
        "| 95 % interval | killed %, timeouts as survivors | minutes |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|",
    ]
    for name, r in mods.items():
        c = r["counts"]
        k = c.get("killed", 0) + c.get("timeout", 0)
        n = k + c.get("survived", 0) + c.get("untested", 0)
        lo, hi = wilson(k, n)
        lines.append(
            f"| {name} | {r.get('population', sum(c.values()))} | {r.get('sampled', sum(c.values()))} | "
            f"{c.get('killed', 0)} | {c.get('timeout', 0)} | {c.get('survived', 0)} | {c.get('untested', 0)} | "
            f"{c.get('not checked', 0)} | {100 * r['score']:.1f} | {100 * lo:.0f} - {100 * hi:.0f} | "
            f"{100 * c.get('killed', 0) / max(1, n):.1f} | {r['seconds'] / 60:.0f} |"
        )
    lines += ["", "Commands, sources and machines:", ""]
    for name, r in mods.items():
        lines.append(
            f"- {name}: `{r.get('command', report['command'])}` on {r.get('machine', report['machine'])}; "
            f"mutated {', '.join('uavswarm/' + s for s in r.get('sources', SOURCES.get(name, [])))}; "
            f"tests {', '.join(r['tests'])}"
        )
    lines += [
        "",
        "Surviving sampled mutants (`mutmut show <name>` in the module's scratch copy shows each):",
        "",
    ]
    for name, r in mods.items():
        if r["survivors"]:
            dev = set(r.get("cpu_equivalent", []))
            lines.append(
                f"- {name}: " + ", ".join(f"`{s}`" + (" (device only)" if s in dev else "") for s in r["survivors"])
            )
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    sys.exit(main())
