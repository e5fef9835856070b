"""Write the generated table of docs/worlds.md (every world preset's rows) from the outputs of the
commands it names.

    python scripts/docs_worlds.py              # run the evaluations below, then write the table
    python scripts/docs_worlds.py --no-run     # write it from the outputs already there
    python scripts/docs_worlds.py --only swarm16_3d

Each preset of ``EVALUATIONS`` runs ``python evaluate.py scenario=<preset>`` with fresh output and
artifacts folders (the shipped policies of ``assets/ppo/`` are found there, as on a new clone) into
``results/worlds/<preset>/``. The presets whose agents ``scripts/docs_agents.py`` evaluates (its
``PRESETS``) are read from its outputs (``results/agents/<name>/``), not run twice. The table is
written between the markers of docs/worlds.md, each world's command, commit and machine stamped in.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import docs_agents as da  # noqa: E402  (the agents' page: the presets it evaluates)
import docs_results as dr  # noqa: E402  (the results page's helpers: running, stamps, number format)

ROOT = dr.ROOT
OUT = os.path.join(ROOT, "results", "worlds")
PAGE = os.path.join(ROOT, "docs", "worlds.md")
MARK = ("<!-- worlds:start (scripts/docs_worlds.py writes this table) -->", "<!-- worlds:end -->")
ANTENNA_MARK = ("<!-- antennas:start (scripts/docs_worlds.py writes this table) -->", "<!-- antennas:end -->")

#: the presets run here (``conf/scenario/<name>.yaml``), beside those of docs_agents.py
EVALUATIONS = ("paper_array", "swarm8_two_jammers_array", "swarm16_3d", "swarm16_3d_array")
#: the antennas' benchmark (its JSON line kept as results/worlds/bench_antennas.json; about 4 minutes here)
BENCHMARKS = {"antennas": ["benchmarks/antennas.py"]}
#: the table's columns: (row of comparison.csv, heading)
COLUMNS = (
    ("null_to_jammer", "formation (null to jammer)"),
    ("ga", "GA (paper budget)"),
    ("cmaes", "CMA-ES"),
    ("ppo", "PPO (epoch)"),
    ("ppo_timeslot", "PPO (closed loop)"),
    ("mappo", "MAPPO"),
)


def _cmd(preset: str) -> str:
    return f"python evaluate.py scenario={preset}"


def run_evaluation(preset: str) -> None:
    print(f"[worlds] {_cmd(preset)}", flush=True)
    out = os.path.join(OUT, preset)
    shutil.rmtree(out, ignore_errors=True)
    dr.run_command(
        ["evaluate.py", f"scenario={preset}", f"out_dir={out}", f"artifacts_dir={os.path.join(out, 'artifacts')}"]
    )
    dr.stamp(preset, OUT)


def sources() -> list[tuple[str, str, str]]:
    """(preset, its comparison.csv, its stamp line) of every world in the table, in the table's order."""
    out = []
    for name, preset in da.PRESETS.items():
        path = os.path.join(da.OUT, name, "worlds", preset, "comparison.csv")
        out.append((preset, path, dr.made(name, da.OUT)))
    for preset in EVALUATIONS:
        out.append((preset, os.path.join(OUT, preset, "worlds", preset, "comparison.csv"), dr.made(preset, OUT)))
    return out


def _ratio(x: float) -> str:
    return f"{x:,.0f}x" if x >= 100 else f"{x:.2g}x" if x < 10 else f"{x:.0f}x"


def table() -> list[str]:
    out = [
        "| world | rule | " + " | ".join(h for _, h in COLUMNS) + " | CMA-ES / GA |",
        "|---|---:|" + "---:|" * (len(COLUMNS) + 1),
    ]
    for preset, path, _ in sources():
        rows = da.read_rows(path)
        if not rows:
            out.append(f"| {preset} | - | " + " | ".join("-" for _ in COLUMNS) + " | not run |")
            continue
        for rule in sorted({r for r, _ in rows}):
            ga, cm = rows.get((rule, "ga")), rows.get((rule, "cmaes"))
            gain = _ratio(float(cm["fitness_mean"]) / float(ga["fitness_mean"])) if ga and cm else "-"
            cells = " | ".join(da.cell(rows, rule, a) for a, _ in COLUMNS)
            out.append(f"| {preset if rule == min(r for r, _ in rows) else ''} | {rule} | {cells} | {gain} |")
    return out


def antenna_table() -> list[str]:
    """``benchmarks/antennas.py``'s rows: per antenna, the GA's mean F per scene and rule (its ratio to
    the paper pattern's GA on the same scenes) and the kernel's throughput."""
    path = os.path.join(OUT, "bench_antennas.json")
    if not os.path.exists(path):
        return ["(not run: `python scripts/docs_worlds.py --only antennas`)"]
    with open(path) as f:
        rows = json.load(f)["rows"]
    cols = sorted({(r["scene"], r["rule"]) for r in rows}, key=lambda c: (c[0] != "paper", c))
    antennas = list(dict.fromkeys(r["antenna"] for r in rows))
    at = {(r["antenna"], r["scene"], r["rule"]): r for r in rows}
    out = [
        "| antenna | "
        + " | ".join(f"{sc.replace('_', ' ')}, rule {ru}" for sc, ru in cols)
        + " | kernel evals/s (paper scene) | / paper pattern |",
        "|---|" + "---:|" * (len(cols) + 2),
    ]
    for a in antennas:
        cells = []
        for sc, ru in cols:
            r = at.get((a, sc, ru))
            cells.append(
                "-"
                if r is None
                else dr.fmt(r["ga_F"]) + (f" ({dr.fmt(r['ga_over_paper'])}x)" if a != antennas[0] else "")
            )
        rate = next((at[(a, sc, ru)] for sc, ru in cols if sc == "paper" and (a, sc, ru) in at), None)
        tail = "- | -" if rate is None else f"{dr.fmt(rate['evals_per_s'], 2)} | {rate['rate_over_paper']:.2f}"
        out.append(f"| {a} | " + " | ".join(cells) + f" | {tail} |")
    return out


def write_page() -> None:
    stamps = [f"- `{_cmd(p)}`: {m}" for p, _, m in sources()]
    part = [
        "Mean F on each world's test scenes (`python scripts/docs_worlds.py`; seed 0). Rules 2-3: the epoch "
        "PPO's plans pass through the collision repair and the closed-loop rows fly inside the safety layer; "
        "collisions (the project's independent check) are shown where not 0. A dash: no row of that kind "
        "(PPO, the closed loop and MAPPO have rows where a policy is shipped in `assets/ppo/`). The worlds of "
        "[Agents and safety](agents.md) come from that page's runs.",
        "",
        *table(),
        "",
        *stamps,
    ]
    da.write_between(PAGE, MARK, part)
    da.write_between(
        PAGE,
        ANTENNA_MARK,
        [
            "`python benchmarks/antennas.py`: the GA at the paper's budget; \"paper\" = the authors' 100 scenes, "
            '"two jammers" = the 50 scenes of `swarm8_two_jammers`; the GA\'s mean F, in brackets its ratio to the '
            "paper pattern's GA on the same scenes; the kernel's throughput on one swarm at one timeslot against the "
            "paper pattern's, in the same run. " + dr.made("antennas", OUT),
            "",
            *antenna_table(),
        ],
    )


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--no-run", action="store_true", help="write the table from the outputs already there")
    p.add_argument("--only", nargs="+", choices=[*EVALUATIONS, *BENCHMARKS], help="run only these commands")
    args = p.parse_args(argv)
    if not args.no_run:
        for name in args.only or [*EVALUATIONS, *BENCHMARKS]:
            if name in BENCHMARKS:
                dr.run_benchmark(name, BENCHMARKS[name], OUT)
                dr.stamp(name, OUT)
            else:
                run_evaluation(name)
    write_page()
    return 0


if __name__ == "__main__":
    sys.exit(main())
