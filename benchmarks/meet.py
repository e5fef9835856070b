"""The ``+meet`` decoding (:func:`uavswarm.planners.seeds.meet`): what it adds to each plan, and what it costs.

``meet`` makes a plan's closest passes exact: per group of UAVs, the timeslot where their
straight paths are closest becomes a meeting (rules 1-2). It searches nothing, so what it
gives a plan says how much of that plan's structure is already there. The reference is the
formation-keeping plan (parallel paths: no pass to make exact), decoded in the same run; the
exhaustive grid optimum is planned here too. With ``--from`` (an ``evaluate.py`` out_dir, as
``scripts/docs_results.py`` leaves in ``results/docs/paper``), every row of its
``samples.npz`` is decoded as well (but per-timeslot plans, whose finals are another plan):
the learners' rows are what ``+meet`` decodes in the table. Reported per rule and plan: mean F
before and after, both as a share of the ``cmaes`` row's mean F where the samples hold it
(else of the grid's), the share of scenes it changed, and microseconds per scene (batched).
One command, a table, a JSON line last:

    python benchmarks/meet.py --from results/docs/paper
    python benchmarks/meet.py --from results/docs/released radio=released
    python benchmarks/meet.py --scenes 10 --rules 2          # no samples: the two plans made here
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time

import numpy as np
import torch

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

from uavswarm import set_threads  # noqa: E402


def _run(overrides):
    from hydra import compose, initialize_config_dir

    from uavswarm.workflows.config import from_hydra, register_configs

    register_configs()
    with initialize_config_dir(config_dir=os.path.join(ROOT, "conf"), version_base="1.3"):
        cfg = compose(config_name="config", overrides=list(overrides))
    return from_hydra(cfg, "evaluate")


def measure(run, rule: int, samples, scenes: int | None) -> list[dict]:
    from uavswarm.physics.geometry import interpolate, keep_formation
    from uavswarm.planners.exhaustive import exhaustive_discrete
    from uavswarm.planners.scenarios import candidate_finals, candidate_score
    from uavswarm.planners.seeds import meet
    from uavswarm.problems.epoch import score_finals
    from uavswarm.workflows import artifacts
    from uavswarm.workflows.learners import cmaes_repair

    prob, _ = artifacts.test_set(run, rule, lambda *a, **k: None).to_problem(run.dtype)
    if scenes is not None:
        prob = prob.subset(slice(0, scenes))
    s = prob.n_scenarios
    geo = prob.geometry
    repair = cmaes_repair(run, rule)
    plans = {
        "formation (reference)": keep_formation(prob.starts, prob.target_cell, geo.corridor_shift_m, geo.altitude_m),
        "exhaustive grid": exhaustive_discrete(prob, dtype=run.dtype).finals,
    }
    suffix = f"_rule{rule}_trajectories"
    for key in sorted(k for k in (samples.files if samples is not None else ()) if k.endswith(suffix)):
        traj = torch.as_tensor(samples[key])[:s].to(prob.starts.dtype)
        if traj.shape[0] != s or not torch.allclose(traj[:, 0], prob.starts, atol=1e-4):
            raise SystemExit(f"--from: {key} is not this configuration's test set (give its overrides)")
        if not torch.allclose(traj, interpolate(prob.starts, traj[:, -1], traj.shape[1]), atol=1e-3):
            continue  # a per-timeslot plan (waypoints): its finals alone are another plan
        name = key[: -len(suffix)]
        for tail in ("repair", "meet", "polish"):  # the samples' keys spell a row's "+" as "_"
            name = name.replace(f"_{tail}", f"+{tail}")
        plans[name] = traj[:, -1]

    def mean_f(finals) -> float:
        sc = score_finals(prob, finals)
        return float(torch.where(sc.feasible, sc.fitness, torch.zeros_like(sc.fitness)).double().mean())

    rows = []
    for name, finals in plans.items():
        scored = candidate_finals(prob, finals, repair)  # the plan as the score sees it
        before = mean_f(scored)
        t0 = time.perf_counter()
        out = candidate_finals(prob, meet(prob, finals, candidate_score(repair)), repair)
        dt = time.perf_counter() - t0
        changed = (out - scored).abs().flatten(1).amax(1) > 0
        rows.append(
            {
                "plan": name,
                "F": before,
                "F_meet": mean_f(out),
                "changed_pct": float(changed.double().mean() * 100),
                "us_per_scene": dt / s * 1e6,
            }
        )
    ref = next((r for r in rows if r["plan"] == "cmaes"), rows[1])
    for r in rows:
        r["share"], r["share_meet"], r["share_of"] = r["F"] / ref["F"], r["F_meet"] / ref["F"], ref["plan"]
    return rows


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--from", dest="source", default=None, help="an evaluate.py out_dir (its samples.npz)")
    ap.add_argument("--rules", nargs="+", type=int, default=[1, 2])
    ap.add_argument("--scenes", type=int, default=None, help="the first K test scenes (default: all)")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("overrides", nargs="*", help="Hydra overrides, as evaluate.py takes them")
    args = ap.parse_args(argv)
    bad = [r for r in args.rules if r not in (1, 2)]
    if bad:
        ap.error(f"--rules {bad}: meet decodes rules 1-2 (rule 3 forbids a meeting)")
    samples = None
    if args.source is not None:
        f = os.path.join(args.source, "samples.npz")
        if not os.path.exists(f):
            ap.error(f"--from {args.source!r}: no samples.npz there (python scripts/docs_results.py leaves one)")
        samples = np.load(f)
    set_threads(args.threads or os.cpu_count())
    run = _run(args.overrides)
    machine = f"{platform.machine()}, {os.cpu_count()} cores, torch {torch.__version__}"
    print(f"the +meet decoding on the test scenes ({run.radio.name}); machine: {machine}")
    print(
        "| rule | plan | F / reference row | +meet | scenes changed | us / scene | reference row |\n"
        "|---:|---|---:|---:|---:|---:|---|"
    )
    out = []
    for rule in args.rules:
        for r in measure(run, rule, samples, args.scenes):
            r = {"rule": rule, **r}
            out.append(r)
            print(
                f"| {rule} | {r['plan']} | {r['share']:.3f} | {r['share_meet']:.3f} | {r['changed_pct']:.0f} % | "
                f"{r['us_per_scene']:.0f} | {r['share_of']} |",
                flush=True,
            )
    result = {"machine": machine, "radio": run.radio.name, "rows": out}
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
