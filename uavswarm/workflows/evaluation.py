"""``python evaluate.py``: every algorithm of ``eval.algorithms`` on the continuous test set under
every rule of ``eval.rules``, all scored by the one scorer under the run's models.

Each algorithm's module gives its rows through ``plan(ctx) -> {row name: Plan}``; this module
scores them (:func:`uavswarm.problems.metrics.plan_metrics`), writes ``comparison.csv``,
``comparison.md``, ``samples.npz`` and the figures into ``out_dir`` (every file atomically),
and refuses to write an empty table.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch

from uavswarm._io import atomic_write
from uavswarm.learning.datasets import GADataset
from uavswarm.physics.geometry import interpolate
from uavswarm.problems.best_known import BestKnown, models_key
from uavswarm.problems.epoch import EpochProblem, repair_plan
from uavswarm.problems.inputs import default_test_inputs_path, load_paper_test_inputs, sample_disc
from uavswarm.problems.metrics import plan_metrics
from uavswarm.workflows import artifacts, registry
from uavswarm.workflows.config import RunConfig
from uavswarm.workflows.outputs import COLUMNS, write_tables

__all__ = ["evaluate", "Plan", "EvalContext", "score_row"]


@dataclass
class Plan:
    """One row's plans: finals [S, N, 2], seconds per decision, and the nulls [S, T, N] when the
    algorithm does not point them at the jammer; ``trajectory`` [S, T, N, D] when the plans are
    flown positions per timeslot (a closed loop's) rather than the linear blend to the finals."""

    finals: torch.Tensor
    seconds_per_decision: float
    nulls: torch.Tensor | None = None
    trajectory: torch.Tensor | None = None


@dataclass
class EvalContext:
    """What an algorithm's ``plan`` gets: the run, the rule, the test set and its problems
    (under the run's models, in the run's dtype), the GA's finals, where results go, a logger."""

    run: RunConfig
    rule: int
    test: GADataset
    problem: EpochProblem
    ga_finals: torch.Tensor
    out_dir: str
    log: Callable
    #: [S] the best known fitness of each test row's scene (``uavswarm.problems.best_known``; NaN: none)
    best_known: np.ndarray | None = None
    #: the held-out set ``problem`` holds (``uavswarm.problems.worlds.HELDOUT_SETS``); "": the test
    #: set's problems. A held-out set has no GA test set behind it: ``ga_finals`` is None and the
    #: planners plan its problems now (``uavswarm.workflows.planners.plan_now``)
    heldout: str = ""

    @property
    def repair_rows(self) -> bool:
        """Whether repaired rows are added (rule 1 has nothing to repair)."""
        return self.run.eval.repair and self.rule > 1

    def repaired(self, plan: Plan) -> Plan:
        """The same plans through the collision repair (the safety layer of the ``+repair`` rows)."""
        import time

        p = self.problem
        t0 = time.perf_counter()
        fixed = repair_plan(p, plan.finals.to(p.starts.dtype))
        return Plan(fixed, plan.seconds_per_decision + (time.perf_counter() - t0) / p.n_scenarios, plan.nulls)


def _bar(total: int, desc: str):
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, unit="step", file=sys.stderr, dynamic_ncols=True)


def rows_fingerprint(run: RunConfig, algorithms=None) -> str:
    """A fingerprint of everything an evaluation's rows depend on: the models, the scenario and
    its parameters, the seed, dtype and device, the data sets, the teacher, every algorithm's
    parameters, the evaluation's settings and the best-known table the gap columns are read from
    (not the rules or algorithms chosen: each unit is kept by its own (rule, algorithm), nor
    threads, figures or where files go)."""
    import dataclasses

    from uavswarm._fingerprint import fingerprint

    ev = run.eval
    return fingerprint(
        {
            "world": run.world(),
            "scenario": run.scenario,
            "scenario_params": dataclasses.asdict(run.scenario_params),
            "seed": run.seed,
            "dtype": run.dtype_name,
            "device": run.device,
            "dataset": run.dataset,
            "teacher": run.teacher,
            "compile": run.compile,
            "params": {a: dataclasses.asdict(run.params_for(a)) for a in sorted(algorithms or ev.algorithms)},
            "eval": {
                k: getattr(ev, k)
                for k in ("test_inputs", "max_inputs", "quick", "repair", "small_ppo_iterations", "small_ppo_envs")
            },
            "best_known": BestKnown.load().fingerprint(),
        }
    )


def evaluate(run: RunConfig, log: Callable = print) -> dict:
    """Score every algorithm of ``run.eval.algorithms`` under every rule of ``run.eval.rules``;
    write the tables, samples and figures into ``run.out_dir``. Each (rule, algorithm) is kept as
    it finishes (:class:`uavswarm.workflows.outputs.RunOutputs`): an interrupted run keeps it, and
    a rerun of the same configuration continues from it (``eval.resume=false`` starts over). With
    ``eval.jobs`` > 1 the units are computed side by side in worker processes first
    (:mod:`uavswarm.workflows.parallel`), and this loop finds their units kept.
    Returns {"rows", "figures"}."""
    from uavswarm.problems import plots
    from uavswarm.workflows import parallel
    from uavswarm.workflows.outputs import RunOutputs

    ev = run.eval
    # fail before any work on an input that cannot be read
    load_paper_test_inputs(ev.test_inputs or default_test_inputs_path(), geometry=run.geometry)
    out_dir = run.out_dir
    out = RunOutputs.open(out_dir, rows_fingerprint(run), resume=ev.resume, log=log)
    log = out.log
    held = {name: _heldout_outputs(run, name, out.log, ev.resume) for name in ev.heldout}
    parallel.evaluate_units(run, (out, *held.values()), ev.algorithms, _unit, log)
    samples, examples = {}, {}
    contexts = _Contexts(run, log)
    bar = _bar(len(ev.rules) * len(ev.algorithms) * (1 + len(ev.heldout)), "evaluate (rule x algorithm)")
    try:
        _units(run, out, contexts.test, samples, examples, bar)
        heldout = [_heldout(run, name, held[name], bar, contexts) for name in ev.heldout]
    finally:
        bar.close()
    rows = out.rows
    write_tables(rows, out_dir)
    out.write_timing()
    atomic_write(os.path.join(out_dir, "samples.npz"), lambda f: np.savez_compressed(f, **samples), suffix=".npz")
    figures = []
    if ev.figures:
        figures.append(plots.radiation_pattern(os.path.join(out_dir, "radiation_pattern.png")))
        for rule, ex in examples.items():
            figures.append(
                plots.trajectories(
                    ex,
                    os.path.join(out_dir, f"trajectories_rule{rule}.png"),
                    title=f"One test scene, every algorithm, rule {rule}",
                )
            )
        figures += _scenario_figures(run, out_dir)
    out.wrote(
        os.path.join(out_dir, "comparison.csv"),
        os.path.join(out_dir, "comparison.md"),
        os.path.join(out_dir, "samples.npz"),
        *figures,
        *(p for h in heldout for p in h),
    )
    _warn_dead_links(rows, run, log)
    log(
        f"[eval] wrote {os.path.join(out_dir, 'comparison.csv')}, comparison.md, samples.npz and {len(figures)} figures"
    )
    out.finish()
    return {"rows": rows, "figures": figures}


class _Contexts:
    """Each rule's evaluation context, on the rule's test set (read once: the table and the
    held-out sets share it)."""

    def __init__(self, run: RunConfig, log: Callable):
        self.run, self.log = run, log
        self.best_known = BestKnown.load()
        self.tests: dict[int, GADataset] = {}

    def test_set(self, rule: int) -> GADataset:
        if rule not in self.tests:
            self.tests[rule] = artifacts.test_set(self.run, rule, self.log)
            self.tests[rule].check_world(self.run.world(), "this evaluation")
        return self.tests[rule]

    def test(self, rule: int) -> EvalContext:
        test = self.test_set(rule)
        prob, ga_finals = test.to_problem(self.run.dtype)
        known = self.best_known.fitness(models_key(test.spec.world(), rule), prob.starts, prob.jammer)
        self.log(f"[eval] rule {rule}: {prob.n_scenarios} test rows")
        return EvalContext(self.run, rule, test, prob, ga_finals, self.run.out_dir, self.log, known)


def _unit(run: RunConfig, rule: int, algo: str) -> None:
    """A worker's part (:mod:`uavswarm.workflows.parallel`): the unit (``rule``, ``algo``) of the
    table and of each held-out set, kept in the folders that :func:`evaluate` opened."""
    import dataclasses

    from uavswarm.workflows.outputs import RunOutputs

    one = dataclasses.replace(run, eval=dataclasses.replace(run.eval, rules=(rule,), algorithms=(algo,)))
    out = RunOutputs(run.out_dir, rows_fingerprint(run))
    contexts = _Contexts(one, out.log)
    bar = _bar(1 + len(run.eval.heldout), f"evaluate rule {rule}, {algo}")
    try:
        _units(one, out, contexts.test, {}, {}, bar)
        for name in run.eval.heldout:
            held = RunOutputs(heldout_dir(run, name), _heldout_fingerprint(run, name), log=out.log)
            _units(one, held, _heldout_context(one, name, held, contexts), {}, {}, bar, what=f"{name}: ")
    finally:
        bar.close()


def _units(run: RunConfig, out, make_context: Callable, samples: dict, examples: dict, bar, what: str = "") -> None:
    """Every (rule, algorithm) unit of the evaluation into ``out``: kept from an earlier run of the
    same configuration, else planned (``plan(ctx)``, the context made once per rule by
    ``make_context(rule)``), scored and saved as it finishes."""
    for rule in run.eval.rules:
        ctx = None
        for algo in run.eval.algorithms:
            bar.set_postfix_str(f"{what}rule {rule}, {algo}")
            unit = out.unit(rule, algo)
            if unit is not None:
                samples.update(unit["samples"])
                examples.setdefault(rule, {}).update(unit["examples"])
                for row in unit["rows"]:
                    out.log(
                        f"[eval] {what}rule {rule} {row['algorithm']:<12} F {row['fitness_mean']:.3e}  "
                        + ("(kept from the earlier run)" if unit["kept"] else "(from its worker process)")
                    )
                bar.update(1)
                continue
            t0 = time.perf_counter()  # the unit's wall time: the rule's test set and what it builds included
            if ctx is None:
                ctx = make_context(rule)
            plans = registry.algorithm(algo).function("plan")(ctx)
            rows, unit_samples, unit_examples = [], {}, {}
            for name, plan in plans.items():
                rows.append(_score(ctx, name, plan, unit_samples, unit_examples))
            wall = time.perf_counter() - t0
            out.save_unit(rule, algo, rows, unit_samples, unit_examples, wall_s=wall)
            out.log(f"[time] {what}rule {rule} {algo}: {wall:.1f} s")
            samples.update(unit_samples)
            examples.setdefault(rule, {}).update(unit_examples)
            bar.update(1)


def heldout_dir(run: RunConfig, name: str) -> str:
    """Where the tables of the held-out set ``name`` go: ``<out_dir>/heldout/<name>/``."""
    return os.path.join(run.out_dir, "heldout", name)


def _heldout_scenes(run: RunConfig) -> int:
    ev = run.eval
    return min(ev.heldout_scenes, ev.max_inputs or ev.heldout_scenes)


def _heldout_fingerprint(run: RunConfig, name: str) -> str:
    from uavswarm._fingerprint import fingerprint

    return fingerprint({"rows": rows_fingerprint(run), "heldout": name, "scenes": _heldout_scenes(run)})


def _heldout_outputs(run: RunConfig, name: str, log: Callable, resume: bool):
    """The held-out set's folder, opened (cleared or resumed) before any unit is computed."""
    from uavswarm.workflows.outputs import RunOutputs

    return RunOutputs.open(heldout_dir(run, name), _heldout_fingerprint(run, name), resume=resume, log=log)


def _heldout_context(run: RunConfig, name: str, out, contexts: _Contexts) -> Callable[[int], EvalContext]:
    from uavswarm.problems.worlds import HELDOUT_SETS, heldout_problem

    scenes = _heldout_scenes(run)

    def context(rule: int) -> EvalContext:
        prob = heldout_problem(
            name,
            rule,
            run.radio,
            run.geometry,
            scenes=scenes,
            seed=run.seed,
            dtype=run.dtype,
            links=run.links,
            continuous_rule3=run.continuous_rule3,
        )
        out.log(f"[eval] held-out set {name!r}, rule {rule}: {scenes} scenes, {HELDOUT_SETS[name]}")
        # the test set: what the learners check their feature layout against
        return EvalContext(run, rule, contexts.test_set(rule), prob, None, out.out_dir, out.log, heldout=name)

    return context


def _heldout(run: RunConfig, name: str, out, bar, contexts: _Contexts) -> list[str]:
    """Every row of the evaluation on the held-out set ``name``
    (:func:`uavswarm.problems.worlds.heldout_problem`, ``eval.heldout_scenes`` scenes, at most
    ``eval.max_inputs``), in its own folder (:func:`heldout_dir`: ``comparison.csv``, ``.md``,
    ``samples.npz``, ``evaluate.log``; ``out``, opened by :func:`_heldout_outputs`), kept unit by
    unit as the main table is. Returns its files."""
    samples: dict = {}
    _units(run, out, _heldout_context(run, name, out, contexts), samples, {}, bar, what=f"{name}: ")
    folder = out.out_dir
    write_tables(out.rows, folder)
    files = [os.path.join(folder, f) for f in ("comparison.csv", "comparison.md", "samples.npz")]
    files.append(out.write_timing())
    atomic_write(files[2], lambda f: np.savez_compressed(f, **samples), suffix=".npz")
    out.wrote(*files)
    out.finish()
    return files + [os.path.join(folder, "evaluate.log")]


def _warn_dead_links(rows: list[dict], run: RunConfig, log: Callable) -> None:
    """Say so when every plan of a rule scores F = 0: the radio settings make every link fail
    (e.g. ``radio.pl_exponent=100``), so the table compares nothing."""
    for rule in sorted({r["rule"] for r in rows}):
        mine = [r for r in rows if r["rule"] == rule]
        if mine and all(r["fitness_mean"] == 0.0 for r in mine):
            r = run.radio
            log(
                f"[eval] WARNING: rule {rule}: every row's mean F is 0 (every plan of every algorithm loses a link "
                f"at every timeslot): the radio settings leave no working link (pl_exponent {r.pl_exponent}, "
                f"UAV power {r.uav_power_dbm} dBm, jammer {r.jammer_power_dbm} dBm); the table compares nothing"
            )


def score_row(
    prob: EpochProblem,
    rule: int,
    name: str,
    plan: Plan,
    reference: torch.Tensor | None,
    samples: dict,
    jammer: Callable | None = None,
    best_known=None,
) -> tuple[dict, dict, torch.Tensor]:
    """One row of a comparison table: the plans scored (:func:`uavswarm.problems.metrics.plan_metrics`, MED
    against ``reference``), their samples stored (``<row>_rule<r>_trajectories``, ``_jammer``,
    ``_fitness``; ``jammer(traj)`` gives what ``_jammer`` holds, default the problems' jammers).
    Returns (table row, metrics, trajectories [S, T, N, D])."""
    finals = plan.finals.to(prob.starts.dtype)
    m = plan_metrics(
        prob,
        finals,
        reference_finals=reference,
        seconds=plan.seconds_per_decision * prob.n_scenarios,
        nulls=plan.nulls,
        trajectory=plan.trajectory,
        best_known=best_known,
    )
    key = name.replace("+", "_")
    traj = (
        interpolate(prob.starts, finals, prob.geometry.timeslots)
        if plan.trajectory is None
        else plan.trajectory.to(prob.starts.dtype)
    )
    samples[f"{key}_rule{rule}_trajectories"] = traj.cpu().numpy().astype(np.float32)
    samples[f"{key}_rule{rule}_jammer"] = (
        (prob.jammer if jammer is None else jammer(traj)).cpu().numpy().astype(np.float32)
    )
    samples[f"{key}_rule{rule}_fitness"] = m["fitness"]
    s = m["summary"]
    return {"rule": rule, "algorithm": name, **{k: s[k] for k in COLUMNS[2:-1]}, "n": prob.n_scenarios}, m, traj


def _score(ctx: EvalContext, name: str, plan: Plan, samples: dict, examples: dict) -> dict:
    prob, rule = ctx.problem, ctx.rule
    row, m, traj = score_row(prob, rule, name, plan, ctx.ga_finals, samples, best_known=ctx.best_known)
    s = m["summary"]
    examples[name] = (
        traj[0].cpu().numpy(),
        prob.jammer[0].cpu().numpy(),
        float(m["fitness"][0]),
        bool(m["collision"][0]),
    )
    where = f"{ctx.heldout}: " if ctx.heldout else ""
    ctx.log(
        f"[eval] {where}rule {rule} {name:<12} F {s['fitness_mean']:.3e}  C_avg {s['c_avg_mean']:.3e}  "
        f"C_min {s['c_min_mean']:.3e}  collisions {s['collision_pct']:5.1f} %  MED {s['med_m']:.1f} m"
    )
    return row


def _scenario_figures(run: RunConfig, out_dir: str) -> list[str]:
    """GA fitness evolution, a multi-epoch mission and an adaptive-movement path (small GA runs),
    under the run's models."""
    from uavswarm.planners.ga import GAConfig
    from uavswarm.planners.scenarios import adaptive, mission, progressing
    from uavswarm.problems import plots

    g = torch.Generator().manual_seed(run.seed)
    starts, jam = load_paper_test_inputs(run.eval.test_inputs or default_test_inputs_path(), geometry=run.geometry)
    k = min(20, starts.shape[0])
    prob = EpochProblem(
        starts[:k], jam[:k], 2, run.radio, run.geometry, continuous_rule3=run.continuous_rule3, links=run.links
    )
    sol = progressing(prob, artifacts.ga_config(run), generator=g)  # the GA's history: the paper's figure
    figs = [
        plots.ga_fitness(
            sol.ga.history,
            os.path.join(out_dir, "ga_fitness.png"),
            f"GA fitness evolution (progressing swarm, rule 2, {k} test scenes)",
        )
    ]
    small = GAConfig(population=30, generations=20)
    kw = dict(continuous_rule3=run.continuous_rule3, links=run.links)
    m = mission(starts[:1], jam[:1], 330.0, 2, run.radio, run.geometry, small, generator=g, **kw)
    figs.append(
        plots.mission_path(
            m.trajectory[0].numpy(),
            int(m.epochs[0]),
            os.path.join(out_dir, "mission.png"),
            jam[0].numpy(),
            title=f"Multi-epoch mission, rule 2: {int(m.epochs[0])} epochs",
        )
    )
    s = sample_disc(1, generator=g)
    tgt, j = torch.tensor([[-250.0, 300.0]]), torch.tensor([[0.0, 500.0]])
    a = adaptive(s, j, tgt, 2, run.radio, run.geometry, small, generator=g, **kw)
    figs.append(
        plots.mission_path(
            a.trajectory[0].numpy(),
            int(a.epochs[0]),
            os.path.join(out_dir, "adaptive.png"),
            j[0].numpy(),
            tgt[0].numpy(),
            f"Adaptive Movement Model: target at {tgt[0].tolist()}, "
            f"rotation {float(a.angle_deg[0]):.1f} deg, {int(a.epochs[0])} epochs",
        )
    )
    return figs
