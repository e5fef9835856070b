"""PPO's learning curves against the paper-budget GA: the default recipe of ``python train.py
algo=ppo rule=R`` per rule and seed.

    python benchmarks/ppo.py                       # rules 1-3, seeds 0 and 1 (trains what is missing)
    python benchmarks/ppo.py --rules 2 --seeds 0   # one curve
    python benchmarks/ppo.py --quick               # a tiny run (rule 2, 64 envs, 2 iterations, 48 test rows)

For every (rule, seed) the policy of that configuration is taken from ``artifacts/`` or the shipped
``assets/ppo/`` when it exists (its ``provenance.json`` keeps the learning curve its training
measured), else trained here through the same workflow as ``train.py`` (so the curve is that
policy's). The curve: after behaviour cloning and every ``algo.eval_interval`` PPO iterations,
the policy's executed plans (through the safety layer where it trains in one) on the authors' 100
test scenes x 24 orderings, mean fitness relative to the GA's on the same rows, against
environment steps and wall time (seconds since training started, behaviour cloning and its data
set included). Printed per run: the final ratio, collisions, and the steps and seconds to 90 % and
to 100 % of the GA (never reached: "-"); a figure of the curves (``--figure``) and one JSON line.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import sys

import torch

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from uavswarm import set_threads  # noqa: E402
from uavswarm.problems.metrics import plan_metrics  # noqa: E402
from uavswarm.workflows import artifacts  # noqa: E402
from uavswarm.workflows.algorithms import ppo  # noqa: E402
from uavswarm.workflows.config import EvalConfig, RunConfig  # noqa: E402


def first_reaching(curve: list[dict], ga: float, share: float) -> dict | None:
    for c in curve:
        if c["fitness_mean"] >= share * ga:
            return c
    return None


def curve_of(run: RunConfig, rule: int, p: ppo.Params, retrain: bool, log) -> tuple[list[dict], dict, str]:
    """(learning curve, test row, where it came from) of the (rule, seed) policy."""
    key = ppo.policy_key(run, rule, p, ppo._bc_fingerprint(run, rule, p, False))
    folder = None if retrain else artifacts.find_ppo(run, rule, key)
    if folder is not None:
        with open(os.path.join(folder, "provenance.json")) as f:
            prov = json.load(f)
        if prov.get("learning_curve"):
            return prov["learning_curve"], prov["test_row"], os.path.relpath(folder, ROOT)
        log(f"{folder} has no learning curve (trained before they were recorded): training again")
    out = ppo._train(
        run, rule, p, os.path.join(run.out_dir, "ppo_benchmark", f"rule{rule}_seed{run.seed}"), log, small=False
    )
    return out["learning_curve"], out["test_row"], "trained here"


def figure(runs: list[dict], path: str) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    colours = {1: "tab:blue", 2: "tab:orange", 3: "tab:green"}
    for r in runs:
        ratio = [c["fitness_mean"] / r["ga_F"] for c in r["curve"]]
        style = "-" if r["seed"] == 0 else "--"
        label = f"rule {r['rule']}, seed {r['seed']}"
        axes[0].plot([c["env_steps"] for c in r["curve"]], ratio, style, color=colours[r["rule"]], label=label)
        axes[1].plot([c["seconds"] for c in r["curve"]], ratio, style, color=colours[r["rule"]], label=label)
    for ax, xl in zip(axes, ("environment steps (decisions)", "wall time (s, from the start of training)")):
        ax.axhline(1.0, color="k", lw=0.8)
        ax.axhline(0.9, color="k", lw=0.5, ls=":")
        ax.set_xlabel(xl)
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("PPO mean fitness / GA's (executed plans, 2,400 test rows)")
    axes[0].legend(fontsize=8)
    fig.suptitle("PPO learning curves against the paper-budget GA")
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rules", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--quick", action="store_true", help="rule 2, seed 0, 64 envs, 2 iterations, 48 test rows")
    ap.add_argument("--retrain", action="store_true", help="train even where a policy with a curve exists")
    ap.add_argument("--artifacts", default=os.path.join(ROOT, "artifacts"))
    ap.add_argument("--out", default=os.path.join(ROOT, "results"), help="where runs trained here log")
    ap.add_argument("--figure", default=os.path.join(ROOT, "results", "ppo_learning_curves.png"))
    ap.add_argument("--threads", default="auto")
    args = ap.parse_args()
    threads = set_threads(args.threads)
    p, ev = ppo.Params(logger="none"), EvalConfig()
    if args.quick:
        args.rules, args.seeds = [2], [0]
        p = dataclasses.replace(p, num_envs=64, iterations_random=2, eval_interval=1, bc_scenes=12, bc_epochs=2)
        ev = EvalConfig(max_inputs=2)
    log = (lambda *_: None) if args.quick else (lambda msg: print(msg, file=sys.stderr, flush=True))
    runs = []
    for rule in args.rules:
        for seed in args.seeds:
            run = RunConfig(
                algo="ppo", rule=rule, seed=seed, params=p, eval=ev, artifacts_dir=args.artifacts, out_dir=args.out
            )
            prob, ga_finals = artifacts.test_set(run, rule, log).to_problem(run.dtype)
            ga = plan_metrics(prob, ga_finals)["summary"]["fitness_mean"]
            curve, row, source = curve_of(run, rule, p, args.retrain or args.quick, log)
            runs.append(
                {
                    "rule": rule,
                    "seed": seed,
                    "ga_F": ga,
                    "ppo_F": row["fitness_mean"],
                    "ratio": row["fitness_mean"] / ga,
                    "collision_pct": row["collision_pct"],
                    "executed": row["executed"],
                    "source": source,
                    "to_90": first_reaching(curve, ga, 0.9),
                    "to_100": first_reaching(curve, ga, 1.0),
                    "curve": curve,
                }
            )
    print(
        f"machine: {platform.machine()} {platform.processor() or ''}, {threads} torch threads, "
        f"torch {torch.__version__}, {p.num_envs} envs x {p.num_steps_per_env} steps per iteration"
    )
    print("| rule | seed | GA F | PPO F (executed) | PPO / GA | collisions % | to 90 % of the GA | to 100 % | source |")
    print("|---:|---:|---:|---:|---:|---:|---|---|---|")

    def at(c):
        return "-" if c is None else f"{c['env_steps']:,} steps, {c['seconds']:.0f} s (it. {c['iteration']})"

    for r in runs:
        print(
            f"| {r['rule']} | {r['seed']} | {r['ga_F']:.3g} | {r['ppo_F']:.3g} | {r['ratio']:.2f} | "
            f"{r['collision_pct']:.1f} | {at(r['to_90'])} | {at(r['to_100'])} | {r['source']} |"
        )
    fig = figure(runs, args.figure)
    print(
        json.dumps(
            {
                "machine": platform.machine(),
                "threads": threads,
                "figure": fig,
                "runs": [
                    {k: v for k, v in r.items() if k != "curve"} | {"curve_points": len(r["curve"])} for r in runs
                ],
            }
        )
    )


if __name__ == "__main__":
    main()
