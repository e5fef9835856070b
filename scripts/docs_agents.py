"""Write the generated part of docs/agents.md from the outputs of the commands it names.

    python scripts/docs_agents.py              # run every command below, then write the page
    python scripts/docs_agents.py --no-run     # write the page from the outputs already there
    python scripts/docs_agents.py --only surge agents

Each evaluation runs ``evaluate.py`` with a fresh artifacts folder (the shipped policies of
``assets/ppo/`` are found there, as on a new clone) into ``results/agents/<name>/``; each benchmark
prints one JSON line, kept as ``results/agents/bench_<name>.json``. The page's tables are written
between the markers of docs/agents.md, with the command, the commit and the machine stamped in.
"""

from __future__ import annotations

import argparse
import csv
import os
import shutil
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import docs_results as dr  # noqa: E402  (the results page's helpers: running, stamps, number format)

ROOT = dr.ROOT
OUT = os.path.join(ROOT, "results", "agents")
PAGE = os.path.join(ROOT, "docs", "agents.md")
MARK = ("<!-- agents:start (scripts/docs_agents.py writes this part) -->", "<!-- agents:end -->")

PRESETS = {
    "patrol": "swarm8_patrol",
    "reactive": "swarm8_reactive",
    "two_jammers": "swarm8_two_jammers",
    "surge": "swarm8_surge",
}
#: the size transfer's worlds: swarm8_patrol's with N UAVs (dense: sequential starts), 20 test scenes;
#: the 16-UAV policy is cloned from 500 drawn scenes (2,000 at N = 16 take 12 minutes per rule here)
SIZE = (
    "scenario=swarm8_patrol scenario.n_uavs={n} scenario.label=swarm{n}_patrol scenario.start_sampler=sequential "
    "scenario.scenes=20 scenario.train_scenes=500"
)
#: the size transfer's observations: an agent's own position (``algo.position``) over the corridor
#: (the world tables' policies) or relative to the target cell in metres, with its K = 4 nearest
#: UAVs, and relative to the target cell with its 2 or 3 nearest (``algo.neighbours``)
POSITIONS = {
    "": [],
    "_target": ["algo.position=target"],
    "_target_k2": ["algo.position=target", "algo.neighbours=2"],
    "_target_k3": ["algo.position=target", "algo.neighbours=3"],
}
#: each observation of POSITIONS as the tables name it
OBSERVATIONS = {
    "": "over the corridor, K = 4 (the world tables')",
    "_target": "to the target cell, K = 4 (`algo.position=target`)",
    "_target_k2": "to the target cell, K = 2 (`algo.position=target algo.neighbours=2`)",
    "_target_k3": "to the target cell, K = 3 (`algo.position=target algo.neighbours=3`)",
}
_M = ["eval.algorithms=[cmaes,mappo]", "algo=mappo"]
#: name -> (evaluate.py overrides, the world's label: its table lands in <out>/worlds/<label>/)
EVALUATIONS = {
    **{k: ([f"scenario={v}"], v) for k, v in PRESETS.items()},
    **{
        "patrol" + tail: (["scenario=swarm8_patrol", *_M, *POSITIONS[tail]], "swarm8_patrol")
        for tail in POSITIONS
        if tail
    },
    **{
        name + tail: ([*SIZE.format(n=n).split(), *_M, *extra, *pos], f"swarm{n}_patrol")
        for tail, pos in POSITIONS.items()
        for name, n, extra in (
            ("n16", 16, []),
            ("n16_from8", 16, ["algo.transfer_from=swarm8_patrol"]),
            ("n32_from8", 32, ["algo.transfer_from=swarm8_patrol"]),
        )
    },
}
#: the agents against the surging jammer under rule 1 with the epoch's reward (``algo.reward=epoch``: log10(1 + F)
#: of each epoch, as the tables score it), PPO's entropy bonus (``algo.entropy_coef``) and 700 iterations, reading
#: their 2 nearest UAVs and the target cell (the size transfer's observation)
SURGE_EPOCH = [
    "algo.position=target",
    "algo.neighbours=2",
    "algo.reward=epoch",
    "algo.entropy_coef=0.02",
    "algo.iterations_random=700",
]
EVALUATIONS["surge_epoch"] = (["scenario=swarm8_surge", *_M, *SURGE_EPOCH, "eval.rules=[1]"], "swarm8_surge")
#: the same training from another seed (its own drawn scenes, cloning rows and test scenes)
EVALUATIONS["surge_epoch_seed1"] = (EVALUATIONS["surge_epoch"][0] + ["seed=1"], "swarm8_surge")
#: the agents' benchmark at every size (16,384 swarms of 64: on random actions the rule-3 layer's
#: projection runs all its rounds, about 2.5 minutes a step on 2 cores; the whole benchmark about 10)
BENCHMARKS = {
    "agents": ["benchmarks/agents.py"],
    "safety": ["benchmarks/safety.py", "--quick"],
}


def _cmd(name: str) -> str:
    return " ".join(["python evaluate.py", *(f'"{o}"' if "[" in o else o for o in EVALUATIONS[name][0])])


def run_evaluation(name: str) -> None:
    overrides, _ = EVALUATIONS[name]
    print(f"[agents] {_cmd(name)}", flush=True)
    out = os.path.join(OUT, name)
    art = os.path.join(out, "artifacts")
    shutil.rmtree(art, ignore_errors=True)
    dr.run_command(["evaluate.py", *overrides, f"out_dir={out}", f"artifacts_dir={art}"])


def read_rows(path: str) -> dict[tuple[int, str], dict]:
    """A comparison.csv as (rule, algorithm) -> its row; {} where it is not there (not run)."""
    if not os.path.exists(path):
        return {}
    with open(path, newline="") as f:
        return {(int(r["rule"]), r["algorithm"]): r for r in csv.DictReader(f)}


def _rows(name: str) -> dict[tuple[int, str], dict]:
    return read_rows(os.path.join(OUT, name, "worlds", EVALUATIONS[name][1], "comparison.csv"))


def _f(rows, rule, algo) -> float | None:
    r = rows.get((rule, algo))
    return None if r is None else float(r["fitness_mean"])


def cell(rows, rule, algo, ref=None) -> str:
    """A row's mean F (and its ratio to ``ref``), its collisions where not 0; a dash where it has none."""
    v = _f(rows, rule, algo)
    if v is None:
        return "-"
    col = float(rows[(rule, algo)]["collision_pct"])
    out = dr.fmt(v) + (f" ({v / ref:.2f}x)" if ref else "")
    return out + (f", {col:.0f} % coll." if col > 0 else "")


def table_presets() -> list[str]:
    out = [
        "| world | rule | MAPPO | IPPO | PPO, closed loop | PPO, epoch | CMA-ES (oracle) | GA |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name, label in PRESETS.items():
        rows = _rows(name)
        if not rows:
            continue
        for rule in (1, 2, 3):
            ref = _f(rows, rule, "cmaes")
            if ref is None:
                continue
            cells = [cell(rows, rule, a, ref) for a in ("mappo", "ippo", "ppo_timeslot", "ppo")]
            out.append(
                f"| {label} | {rule} | " + " | ".join(cells) + f" | {dr.fmt(ref)} | {cell(rows, rule, 'ga', ref)} |"
            )
    return out


def table_scenes() -> list[str]:
    """MAPPO against CMA-ES scene by scene: the share of the test scenes where MAPPO's F is at
    least CMA-ES's, the median of the per-scene ratios, and the mean log10(1 + F) of each."""
    import numpy as np

    out = [
        "| world | rule | scenes MAPPO >= CMA-ES | median ratio | mean log10(1 + F): MAPPO | CMA-ES |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for name, label in PRESETS.items():
        path = os.path.join(OUT, name, "worlds", label, "samples.npz")
        if not os.path.exists(path):
            continue
        d = np.load(path)
        for rule in (1, 2, 3):
            a, c = f"mappo_rule{rule}_fitness", f"cmaes_rule{rule}_fitness"
            if a not in d.files or c not in d.files:
                continue
            m, o = d[a].astype(np.float64), d[c].astype(np.float64)
            ratio = m / np.maximum(o, 1e-300)
            out.append(
                f"| {label} | {rule} | {100 * np.mean(m >= o):.0f} % | {np.median(ratio):.2f}x | "
                f"{np.mean(np.log10(1 + m)):.2f} | {np.mean(np.log10(1 + o)):.2f} |"
            )
    return out


def spread(traj) -> list[float]:
    """Per timeslot, the mean over scenes and UAVs of the distance to the swarm's centroid:
    trajectories [S, T, N, D] (a numpy array)."""
    import numpy as np

    c = traj.mean(2, keepdims=True)
    return np.linalg.norm(traj - c, axis=-1).mean(-1).mean(0).tolist()


def table_surge() -> list[str]:
    """Rule 1 against the surging jammer: the world table's MAPPO, MAPPO with the epoch's reward
    (:data:`SURGE_EPOCH`) and CMA-ES, each row's mean F, its ratio to CMA-ES, the share of scenes
    where it is at least CMA-ES, the median per-scene ratio, and the UAVs' mean distance to their
    centroid at every timeslot (how the swarm gathers)."""
    import numpy as np

    label = PRESETS["surge"]
    got = []
    tuned = "MAPPO, epoch's reward"
    for name, row, what in (
        ("surge", "mappo", "MAPPO (the world table's), seed 0"),
        ("surge_epoch", "mappo", f"{tuned}, seed 0"),
        ("surge_epoch", "cmaes", "CMA-ES (oracle), seed 0"),
        ("surge_epoch_seed1", "mappo", f"{tuned}, seed 1"),
        ("surge_epoch_seed1", "cmaes", "CMA-ES (oracle), seed 1"),
    ):
        path = os.path.join(OUT, name, "worlds", label, "samples.npz")
        if not os.path.exists(path):
            return []
        d = np.load(path)
        if f"{row}_rule1_fitness" not in d.files or "cmaes_rule1_fitness" not in d.files:
            return []
        f, ref = (d[f"{r}_rule1_fitness"].astype(np.float64) for r in (row, "cmaes"))
        got.append((what, f, ref, d[f"{row}_rule1_trajectories"]))
    t = got[0][3].shape[1]
    out = [
        "| row | mean F | x CMA-ES | scenes >= CMA-ES | median ratio | "
        + " | ".join(f"spread t={k} m" for k in range(t))
        + " |",
        "|---|---:|---:|---:|---:|" + "---:|" * t,
    ]
    for what, f, ref, traj in got:
        ratio = f / np.maximum(ref, 1e-300)
        out.append(
            f"| {what} | {dr.fmt(float(f.mean()))} | {f.mean() / ref.mean():.2f}x | {100 * np.mean(f >= ref):.0f} % | "
            f"{np.median(ratio):.2f}x | " + " | ".join(f"{v:.1f}" for v in spread(traj)) + " |"
        )
    return out


def table_sizes() -> list[str]:
    """Per observation of the own position and rule: the 8-UAV policy in its own world, the policy
    trained at 16 and the 8-UAV one at 16 (its ratio to the former, and to the best of the
    policies trained at 16), and the 8-UAV one at 32, beside CMA-ES."""
    out = [
        "| observation | rule | 8 UAVs: the 8-UAV policy | 16 UAVs: trained at 16 | 16 UAVs: the 8-UAV policy "
        "| x trained at 16 | x the best trained at 16 | CMA-ES at 16 | 32 UAVs: the 8-UAV policy | CMA-ES at 32 |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    row = "mappo_from_swarm8_patrol"
    top: dict[int, tuple[float, str]] = {}  # rule -> the highest x the best trained at 16, its observation
    for tail in POSITIONS:
        home, native = _rows("patrol" + tail), _rows("n16" + tail)
        moved16, moved32 = _rows("n16_from8" + tail), _rows("n32_from8" + tail)
        for rule in (1, 2, 3):
            own, moved = _f(native, rule, "mappo"), _f(moved16, rule, row)
            best = max((v for v in (_f(_rows("n16" + t), rule, "mappo") for t in POSITIONS) if v), default=None)
            ratio = f"{moved / own:.2f}x" if own and moved is not None else "-"
            vs_best = f"{moved / best:.2f}x" if best and moved is not None else "-"
            if best and moved is not None and moved / best > top.get(rule, (-1.0, ""))[0]:
                top[rule] = (moved / best, tail)
            c8, c16, c32 = _f(home, rule, "cmaes"), _f(moved16, rule, "cmaes"), _f(moved32, rule, "cmaes")
            out.append(
                f"| {OBSERVATIONS[tail] if rule == 1 else ''} | {rule} | {cell(home, rule, 'mappo', c8)} | "
                f"{cell(native, rule, 'mappo', c16)} | {cell(moved16, rule, row, c16)} | {ratio} | {vs_best} | "
                f"{dr.fmt(c16) if c16 else '-'} | {cell(moved32, rule, row, c32)} | {dr.fmt(c32) if c32 else '-'} |"
            )
    if top:
        out += [
            "",
            "Per rule, the 8-UAV policy that flies 16 UAVs best, against the best policy trained at 16 (any "
            "observation): "
            + "; ".join(f"rule {r}: {v:.2f}x, {OBSERVATIONS[t]}" for r, (v, t) in sorted(top.items()))
            + ".",
        ]
    return out


def bench_lines() -> list[str]:
    out = []
    a = dr.bench("agents", OUT)
    if a:
        out += [
            f"**Throughput** (`python {' '.join(BENCHMARKS['agents'])}`; {a['machine']}): agent-steps per second of "
            "the per-agent task (rule 3, the safety layer on), against PettingZoo's `ParallelEnv` stepping one "
            "scene at a time in the same run. " + dr.made("agents", OUT),
            "",
            "| UAVs | swarms | agent-steps/s | ParallelEnv | x |",
            "|---:|---:|---:|---:|---:|",
        ]
        for r in a["agents"]:
            ref = r["reference_agent_steps_per_s"]
            out.append(
                f"| {r['n_uavs']} | {r['num_envs']:,} | {dr.fmt(r['agent_steps_per_s'])} | {dr.fmt(ref)} | "
                f"{r['agent_steps_per_s'] / ref:.0f} |"
            )
        s = a.get("sb3")
        if s:
            out += [
                "",
                f"stable-baselines3 on the paper's epoch task (rule 2): `uavswarm.sb3_vec_env` steps "
                f"{dr.fmt(s['vec_env_steps_per_s'])} environment steps/s against {dr.fmt(s['single_env_steps_per_s'])} "
                f'for `DummyVecEnv` over `gym.make("UAVSwarm-v0")` '
                f"({s['vec_env_steps_per_s'] / s['single_env_steps_per_s']:.0f}x); SB3's PPO, learning included, "
                f"{dr.fmt(s['ppo_vec_env_steps_per_s'])} against {dr.fmt(s['ppo_single_env_steps_per_s'])} steps/s.",
            ]
        out.append("")
    sf = dr.bench("safety", OUT)
    if sf:
        out += [
            f"**The safety layer's parts** (`python {' '.join(BENCHMARKS['safety'])}`; {sf['episodes']} episodes "
            f"per case; {sf['machine']}): the share of steps that break the rule (rule 2: of the epochs' ends), "
            "the mean distance from the wanted position per UAV-step, and milliseconds per step. "
            + dr.made("safety", OUT),
            "",
            "| world | rule | actions | variant | broken % | deviation (m) | ms/step |",
            "|---|---:|---|---|---:|---:|---:|",
        ]
        for r in sf["rows"]:
            out.append(
                f"| {r['world']} | {r['rule']} | {r['actions']} | {r['variant']} | {r['broken_pct']:.1f} | "
                f"{r['mean_deviation_m']:.1f} | {r['ms_per_step']:.1f} |"
            )
        out.append("")
    return out


def write_page() -> None:
    stamps = "; ".join(f"`{_cmd(k)}`" for k in PRESETS)
    made = dr.made("patrol", OUT)
    part = [
        "### The agents against the centralised rows",
        "",
        f"From {stamps}. {made} Each cell is the mean F on the world's 50 test scenes and its ratio to "
        "CMA-ES's, which plans every scene with the jammers' future (paths and power) known; the agents and the "
        "closed-loop PPO see only the present. Rules 2-3: every closed-loop row flies inside the safety layer "
        "(collisions are counted by the project's independent check, and shown where not 0); the epoch PPO's "
        "plans pass through the collision repair. A dash: no policy of that kind is shipped for it.",
        "",
        *table_presets(),
        "",
        "Scene by scene (the same runs): a mean F is carried by a row's best scenes, so the share of scenes "
        "where MAPPO is at least CMA-ES, the median of the per-scene ratios and the mean of the logs tell how "
        "often the agents beat the oracle.",
        "",
        *table_scenes(),
        "",
        *_surge_part(),
        "### One policy, another swarm size",
        "",
        "From "
        + ", ".join(f"`{_cmd(n + t)}`" for t in POSITIONS for n in ("n16", "n16_from8", "n32_from8"))
        + " and "
        + ", ".join(f"`{_cmd('patrol' + t)}`" for t in POSITIONS if t)
        + f". {dr.made('n16_from8_target', OUT)} An 8-UAV MAPPO policy of swarm8_patrol "
        "flies 16 and 32 UAVs without retraining (its observation does not depend on N), on 20 test scenes of "
        "swarm8_patrol's world grown to that size, against a policy trained at 16 with the same observation "
        "(behaviour cloning on 500 drawn scenes, then the same 200 PPO iterations), against the best of the "
        "policies trained at 16, and against CMA-ES (in brackets: the ratio to CMA-ES). The first column is the "
        "8-UAV policy in its own world (50 test scenes). The grown world's cells and corridor are sqrt(N / 4) "
        "times the paper's, so an agent that reads its position over the corridor reads other metres at every N "
        "(the policy's steps are metres); relative to the target cell in metres, as it reads its neighbours, it "
        "reads the same distances. An agent observes its K nearest UAVs (`algo.neighbours`, 4 in the world tables): "
        "at 8 UAVs four neighbours are most of the swarm, at 16 they are a quarter of it. Under rule 1 the best plan "
        "piles the swarm on one point, and F grows steeply as the pile tightens; an 8-UAV policy that reads fewer "
        "neighbours steers by the target cell more, and gathers 16 UAVs more tightly (`scripts/transfer_spread.py` "
        "measures the pile's spread).",
        "",
        *table_sizes(),
        "",
        "### Throughput and the safety layer",
        "",
        *bench_lines(),
    ]
    write_between(PAGE, MARK, part)


def _surge_part() -> list[str]:
    table = table_surge()
    if not table:
        return []
    return [
        "### Against the surging jammer, on the epoch's reward",
        "",
        f"From `{_cmd('surge')}`, `{_cmd('surge_epoch')}` and `{_cmd('surge_epoch_seed1')}`. "
        f"{dr.made('surge_epoch', OUT)} swarm8_surge's jammer "
        "adds 3 dB after every timeslot whose weakest link reaches 10 kbit/s. Rule 1, on the world's 50 test scenes: "
        "the world table's MAPPO, trained on the timeslots' reward log10(1 + F_t), and MAPPO trained on the "
        "epoch's, log10(1 + F) as the tables score an epoch, with PPO's entropy bonus and 700 iterations (`"
        + " ".join(SURGE_EPOCH)
        + "`), from two seeds; each row against CMA-ES on the same scenes (seed 1 draws its own test scenes, "
        "cloning rows and training scenes). The last columns: the UAVs' mean distance to their centroid at each "
        "timeslot, over the scenes.",
        "",
        *table,
        "",
    ]


def write_between(page_path: str, mark: tuple[str, str], part: list[str]) -> None:
    """Replace what stands between a page's two markers with ``part``'s lines."""
    with open(page_path) as f:
        page = f.read()
    a, b = page.index(mark[0]) + len(mark[0]), page.index(mark[1])
    with open(page_path, "w") as f:
        f.write(page[:a] + "\n" + "\n".join(part).rstrip() + "\n" + page[b:])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--no-run", action="store_true", help="write the page from the outputs already there")
    p.add_argument("--only", nargs="+", choices=[*EVALUATIONS, *BENCHMARKS], help="run only these commands")
    args = p.parse_args(argv)
    if not args.no_run:
        for name in args.only or [*EVALUATIONS, *BENCHMARKS]:
            if name in EVALUATIONS:
                run_evaluation(name)
            else:
                dr.run_benchmark(name, BENCHMARKS[name], OUT)
            dr.stamp(name, OUT)
    write_page()
    return 0


if __name__ == "__main__":
    sys.exit(main())
