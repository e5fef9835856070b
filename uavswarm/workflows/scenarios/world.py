"""scenario=world: scenes beyond the paper (``uavswarm.problems.worlds.WorldConfig``: N UAVs, J jammers, a
motion model). The presets in ``conf/scenario/`` (``swarm8_two_jammers``, ``swarm8_patrol``,
``swarm8_reactive``) are this scenario with other values.

- ``python train.py algo=ga|cmaes scenario=<preset> rule=R``: the planner on the world's test
  scenes; trajectories, jammer paths and fitness into the run directory.
- ``python evaluate.py scenario=<preset>``: every algorithm of ``eval.algorithms`` that plans such
  worlds (registry ``Entry.worlds``: the planners and the baselines) under every rule of
  ``eval.rules``, and the formation-keeping baseline ``null_to_jammer`` always (PPO and the
  learners where trained for this world: ``python train.py algo=ppo|knn|rf|xgb scenario=<preset>
  rule=R``; a learner also through the safety layer, ``+repair``; with the default
  ``eval.algorithms``, the agents too, ``registry.WORLD_ROWS``: MAPPO and IPPO where trained);
  ``comparison.csv`` / ``.md``, ``samples.npz`` and one trajectory figure per rule (with the jammers' paths) into
  ``<out_dir>/worlds/<label>``. The others are named and skipped (the exhaustive search and the
  gradient planner plan the paper's world only).
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np
import torch

from uavswarm._io import atomic_write
from uavswarm.problems.worlds import WorldConfig
from uavswarm.workflows import registry
from uavswarm.workflows.scenarios import save_npz


class Params(WorldConfig):
    """The world's description (:class:`uavswarm.problems.worlds.WorldConfig`)."""


def problems(run, rule: int):
    return run.scenario_params.problems(
        rule,
        run.radio,
        run.geometry,
        seed=run.seed,
        dtype=run.dtype,
        links=run.links,
        continuous_rule3=run.continuous_rule3,
    )


def jammer_paths(prob, traj: torch.Tensor) -> torch.Tensor:
    """Where the jammers are while the plans [S, T, N, 2] are flown: [S, T, J, 2]."""
    jam = prob.jammers_at(traj.unsqueeze(1)).squeeze(1)
    return jam.expand(traj.shape[0], traj.shape[1], *jam.shape[-2:])


def run(run, run_dir: str, log) -> dict:
    from uavswarm.problems import plots
    from uavswarm.problems.metrics import plan_metrics

    sp = run.scenario_params
    prob = problems(run, run.rule)
    plan = registry.algorithm(run.algo).function("plan_problem")(run, prob)
    m = plan_metrics(prob, plan.finals, nulls=plan.nulls, seconds=plan.seconds_per_decision * prob.n_scenarios)
    from uavswarm.physics.geometry import interpolate

    traj = interpolate(prob.starts, plan.finals.to(prob.starts.dtype), prob.geometry.timeslots)
    save_npz(
        os.path.join(run_dir, "world.npz"),
        trajectory=traj.numpy(),
        jammer_path=jammer_paths(prob, traj).numpy(),
        fitness=m["fitness"],
        collision=m["collision"],
    )
    plots.world_trajectories(
        {run.algo: _example(prob, traj, m)},
        prob.geometry,
        os.path.join(run_dir, "world.png"),
        title=f"{sp.label}: {sp.describe()}, rule {run.rule}",
    )
    s = m["summary"]
    log(
        f"[{run.algo}] world {sp.label} ({sp.describe()}), rule {run.rule}: mean F {s['fitness_mean']:.3e}, "
        f"collisions {s['collision_pct']:.1f} %"
    )
    return {"fitness_mean": s["fitness_mean"], "collision_pct": s["collision_pct"]}


def _example(prob, traj, m, index: int = 0):
    return (
        traj[index].cpu().numpy(),
        jammer_paths(prob, traj)[index].cpu().numpy(),
        float(m["fitness"][index]),
        bool(m["collision"][index]),
    )


def _world_algos(run) -> tuple[list[str], list[str]]:
    """(the algorithms of the world's table, those of ``eval.algorithms`` that plan the paper's world only)."""
    ev = run.eval
    algos = [a for a in ev.algorithms if registry.algorithm(a).worlds]  # PPO's row where a policy is trained
    if tuple(ev.algorithms) == registry.DEFAULT_ROWS:  # the default table: the agents' rows too, where trained
        algos += [a for a in registry.WORLD_ROWS if a not in algos]
    skipped = [a for a in ev.algorithms if a not in algos]
    if algos and "null_to_jammer" not in algos:  # every world's table has its no-planning baseline
        algos.append("null_to_jammer")
    if not algos:
        raise ValueError(
            f"eval.algorithms {list(ev.algorithms)}: none plans a world beyond the paper; expected some of "
            f"{[n for n, e in registry.ALGORITHMS.items() if e.worlds]}"
        )
    return algos, skipped


def _out_dir(run) -> str:
    return os.path.join(run.out_dir, "worlds", run.scenario_params.label)


def evaluate(run, log) -> dict:
    from tqdm.auto import tqdm

    from uavswarm.problems import plots
    from uavswarm.workflows import parallel
    from uavswarm.workflows.outputs import write_tables

    sp, ev = run.scenario_params, run.eval
    algos, skipped = _world_algos(run)
    if skipped:
        log(
            f"[eval] world {sp.label}: skipping {skipped}: they plan the paper's world only (one static jammer, "
            "the grid)"
        )
    from uavswarm.workflows.evaluation import rows_fingerprint
    from uavswarm.workflows.outputs import RunOutputs

    out_dir = _out_dir(run)
    out = RunOutputs.open(out_dir, rows_fingerprint(run, algos), resume=ev.resume, log=log, key=f"out_dir ({out_dir})")
    log = out.log
    log(f"[eval] world {sp.label}: {sp.describe()}; results into {out_dir}")
    parallel.evaluate_units(run, (out,), algos, _rule_worker, log, by_rule=True)  # MED against the GA's
    samples, figures = {}, []
    bar = tqdm(
        total=len(ev.rules) * len(algos),
        desc=f"evaluate {sp.label} (rule x algorithm)",
        unit="step",
        file=sys.stderr,
        dynamic_ncols=True,
    )
    try:
        for rule in ev.rules:
            examples, prob = _rule_units(run, out, rule, algos, samples, bar)
            if ev.figures and examples:
                geo = (prob or problems(run, rule)).geometry
                figures.append(
                    plots.world_trajectories(
                        examples,
                        geo,
                        os.path.join(out_dir, f"trajectories_rule{rule}.png"),
                        title=f"{sp.label} ({sp.describe()}), rule {rule}: test scene 0",
                    )
                )
    finally:
        bar.close()
    rows = out.rows
    write_tables(rows, out_dir)
    out.write_timing()
    atomic_write(os.path.join(out_dir, "samples.npz"), lambda f: np.savez_compressed(f, **samples), suffix=".npz")
    out.wrote(*(os.path.join(out_dir, f) for f in ("comparison.csv", "comparison.md", "samples.npz")), *figures)
    log(
        f"[eval] wrote {os.path.join(out_dir, 'comparison.csv')}, comparison.md, samples.npz and {len(figures)} figures"
    )
    out.finish()
    return {"rows": rows, "figures": figures, "out_dir": out_dir, "skipped": skipped}


def _rule_worker(run, rule: int) -> None:
    """A worker's part (:mod:`uavswarm.workflows.parallel`): every unit of ``rule``, kept in the
    folder that :func:`evaluate` opened."""
    from tqdm.auto import tqdm

    from uavswarm.workflows.evaluation import rows_fingerprint
    from uavswarm.workflows.outputs import RunOutputs

    algos, _ = _world_algos(run)
    out = RunOutputs(_out_dir(run), rows_fingerprint(run, algos))
    bar = tqdm(total=len(algos), desc=f"evaluate rule {rule}", unit="step", file=sys.stderr, dynamic_ncols=True)
    try:
        _rule_units(run, out, rule, algos, {}, bar)
    finally:
        bar.close()


def _rule_units(run, out, rule: int, algos: list[str], samples: dict, bar):
    """Every unit of ``rule`` into ``out``: kept from an earlier run (or a worker), else planned,
    scored and saved as it finishes. Returns (the example trajectories of test scene 0 by row, the
    rule's problems or None when every unit was kept)."""
    from uavswarm.workflows.evaluation import score_row

    sp, log = run.scenario_params, out.log
    prob = None
    examples, reference = {}, None
    for algo in sorted(algos, key=lambda a: a != "ga"):  # the GA first: the other rows' MED reference
        bar.set_postfix_str(f"rule {rule}, {algo}")
        unit = out.unit(rule, algo)
        if unit is not None:  # finished by an earlier run of this configuration (or a worker of this one)
            samples.update(unit["samples"])
            examples.update(unit["examples"])
            if reference is None and unit["extra"] is not None:
                reference = unit["extra"]
            log(
                f"[eval] {sp.label} rule {rule} {algo}: "
                + ("kept from the earlier run" if unit["kept"] else "from its worker process")
            )
            bar.update(1)
            continue
        t0 = time.perf_counter()  # the unit's wall time, what it builds included
        prob = problems(run, rule) if prob is None else prob
        plans = registry.algorithm(algo).function("plan_problem")(run, prob)
        if plans is None:  # nothing trained for this world (PPO, the learners): named, the row left out
            log(
                f"[eval] {sp.label} rule {rule} {algo}: nothing of this world trained; "
                f"python train.py algo={algo} scenario={sp.label} rule={rule} trains it"
            )
            bar.update(1)
            continue
        rows, unit_samples, unit_examples, first = [], {}, {}, reference is None
        for name, plan in plans.items() if isinstance(plans, dict) else [(algo, plans)]:
            # MED against the GA's plans (or the first row's)
            reference = plan.finals.to(prob.starts.dtype) if reference is None else reference
            row, m, traj = score_row(
                prob, rule, name, plan, reference, unit_samples, jammer=lambda tr: jammer_paths(prob, tr)
            )
            s = m["summary"]
            label = registry.algorithm(algo).label or algo
            unit_examples[label + name[len(algo) :]] = _example(prob, traj, m)
            rows.append(row)
            log(
                f"[eval] {sp.label} rule {rule} {name:<14} F {s['fitness_mean']:.3e}  C_min "
                f"{s['c_min_mean']:.3e}  collisions {s['collision_pct']:5.1f} %  "
                f"{s['time_per_decision_s']:.2e} s/decision"
            )
        wall = time.perf_counter() - t0
        out.save_unit(rule, algo, rows, unit_samples, unit_examples, extra=reference if first else None, wall_s=wall)
        log(f"[time] {sp.label} rule {rule} {algo}: {wall:.1f} s")
        samples.update(unit_samples)
        examples.update(unit_examples)
        bar.update(1)
    return examples, prob
