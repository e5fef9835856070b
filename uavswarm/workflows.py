"""uavswarm.workflows: what ``train.py`` and ``evaluate.py`` do, without Hydra.

Both take a :class:`uavswarm.config.RunConfig`. Artefacts live in a stable folder
(``artifacts_dir``) that :func:`evaluate` finds:

    {artifacts}/datasets/{discrete|continuous}_rule{r}_{radio}.npz
    {artifacts}/models/{knn|rf|xgb}_rule{r}_{radio}.pkl
    {artifacts}/ppo/rule{r}_{radio}/policy.pt  (+ history.json, reward_curve.png)

:func:`evaluate` scores every algorithm on the continuous test set under every rule and writes
``comparison.csv``, ``comparison.md``, ``samples.npz`` and the figures into ``out_dir``. What
it needs and cannot find it makes first (small versions, minutes on a CPU), and says so.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import shutil
import time
from typing import Callable

import numpy as np
import torch

from . import datasets as ds
from . import radio
from .config import DEFAULT_SAFETY_RULES, RunConfig
from .env import EnvConfig
from .geometry import GeometryConfig, interpolate, repair_finals
from .metrics import plan_metrics
from .scenarios import FORMATIONS, EpochProblem, load_paper_test_inputs, sample_disc
from .sl import SLConfig, SwarmRegressor
from .solvers import adaptive, mission, null_to_jammer, progressing, random_finals, static_antenna, static_formation

__all__ = ["train", "evaluate", "artifact_paths", "COLUMNS"]

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ASSETS = os.path.join(ROOT, "assets")
COLUMNS = ["rule", "algorithm", "fitness_mean", "c_avg_mean", "c_min_mean", "collision_pct", "time_per_decision_s",
           "med_m", "fitness_median", "fitness_ci_low", "fitness_ci_high", "log10_fitness_mean",
           "fitness_feasible_mean", "n"]
SMALL_RUNS = (0, 12740, 28)  # the shipped small discrete sets: every 28th run


def artifact_paths(run: RunConfig, rule: int) -> dict[str, str]:
    a, tag = run.artifacts_dir, f"rule{rule}_{run.radio.name}"
    return {
        "discrete": os.path.join(a, "datasets", f"discrete_{tag}.npz"),
        "discrete_small": os.path.join(a, "datasets", f"discrete_small_{tag}.npz"),
        "continuous": os.path.join(a, "datasets", f"continuous_{tag}.npz"),
        "models": os.path.join(a, "models"),
        "ppo": os.path.join(a, "ppo", tag),
    }


def _model_path(run: RunConfig, learner: str, rule: int) -> str:
    return os.path.join(artifact_paths(run, rule)["models"], f"{learner}_rule{rule}_{run.radio.name}.pkl")


def _standard(run: RunConfig) -> bool:
    """The shipped assets were made with the standard preset and the paper's null-steering antenna."""
    from .radio import RadioConfig

    return run.radio == RadioConfig.preset("standard")


# ----------------------------------------------------------------------------------------------
# data sets


def training_set(run: RunConfig, rule: int, log: Callable = print, small: bool | None = None) -> ds.GADataset:
    """The discrete GA data set for the rule: the full one (generated when missing) or the small one."""
    small = run.dataset == "small" if small is None else small
    p = artifact_paths(run, rule)
    if small:
        if _standard(run):
            return ds.load(os.path.join(ASSETS, f"ga_discrete_small_rule{rule}.npz"))
        path = p["discrete_small"]
        spec = ds.DatasetSpec(kind="discrete", rule=rule, radio=run.radio.name, runs=SMALL_RUNS, chunk_runs=455)
    else:
        path = p["discrete"]
        spec = ds.DatasetSpec(kind="discrete", rule=rule, radio=run.radio.name)
    if not os.path.exists(path):
        log(f"[data] {path} is missing: generating the {'small' if small else 'full'} discrete GA data set "
            f"for rule {rule} ({'455' if small else '12,740'} GA runs)")
        ds.generate(spec, path)
    return ds.load(path)


def test_set(run: RunConfig, rule: int, log: Callable = print) -> ds.GADataset:
    """The continuous GA test set (the authors' 100 inputs x 24 orderings unless eval says otherwise)."""
    inputs, k = run.eval.get("test_inputs"), run.eval.get("max_inputs")
    if inputs is None and k is None and _standard(run):
        return ds.load(os.path.join(ASSETS, f"ga_continuous_rule{rule}.npz"))
    spec = ds.DatasetSpec(kind="continuous", rule=rule, radio=run.radio.name, test_inputs=inputs,
                          runs=(0, int(k), 1) if k is not None else None, chunk_runs=100)
    path = artifact_paths(run, rule)["continuous"].replace(".npz", f"_{spec.fingerprint()}.npz")
    if not os.path.exists(path):
        log(f"[data] generating the continuous GA test set for rule {rule} ({path})")
        ds.generate(spec, path, progress=False)
    return ds.load(path)


# ----------------------------------------------------------------------------------------------
# train


def train(run: RunConfig, run_dir: str, log: Callable = print) -> dict:
    """Train / run the configured algorithm; returns a summary (also written to run_dir)."""
    os.makedirs(run_dir, exist_ok=True)
    t0 = time.perf_counter()
    radio.set_compile(run.compile)
    if run.algo == "ga":
        out = _train_ga(run, run_dir, log)
    elif run.algo in ("knn", "rf", "xgb"):
        data = training_set(run, run.rule, log)
        log(f"[{run.algo}] fitting on {len(data):,} rows ({os.path.basename(data.path)})")
        model = SwarmRegressor(run.sl).fit(data)
        path = model.save(_model_path(run, run.algo, run.rule))
        model.save(os.path.join(run_dir, os.path.basename(path)))
        summary = _score_on_test(run, run.rule, run.algo, model, log)
        out = {"model": path, "fit_s": model.meta["fit_seconds"], **summary}
    elif run.algo == "ppo":
        out = _train_ppo(run, run_dir, log, small=False)
    else:
        test = test_set(run, run.rule, log)
        prob, ga_finals = test.to_problem(run.radio)
        finals, sec = _baseline_finals(run, prob)
        out = plan_metrics(prob, finals, reference_finals=ga_finals, seconds=sec)["summary"]
        log(f"[{run.algo}] rule {run.rule}: {json.dumps(out)}")
    out = {"algo": run.algo, "rule": run.rule, "seconds": time.perf_counter() - t0, **out}
    with open(os.path.join(run_dir, "summary.json"), "w") as f:
        json.dump(out, f, indent=1, default=str)
    return out


def _train_ga(run: RunConfig, run_dir: str, log) -> dict:
    p, g = run.algo_params, torch.Generator().manual_seed(run.seed)
    if p.get("task", "scenario") == "dataset":
        kind = p.get("kind", "discrete")
        spec = ds.DatasetSpec(kind=kind, rule=run.rule, radio=run.radio.name, ga=run.ga, seed=run.seed)
        path = artifact_paths(run, run.rule)[kind]
        log(f"[ga] building the {kind} data set for rule {run.rule} into {path}"
            + (f" (shard {p.get('shard')} of {p.get('num_shards')})" if p.get("shard") is not None else ""))
        done = ds.generate(spec, path, shard=p.get("shard"), num_shards=int(p.get("num_shards") or 1), device=run.device)
        return {"dataset": done, "complete": done is not None}
    from . import plots

    name, sp = run.scenario, run.scenario_params
    geo = GeometryConfig()
    if name == "static_antenna":
        pos = torch.tensor(list(FORMATIONS.values())).repeat(len(sp["jammers"]), 1, 1)
        jam = torch.tensor(sp["jammers"]).repeat_interleave(len(FORMATIONS), 0)
        sol = static_antenna(pos, jam, run.radio, run.ga, generator=g)
        from .radio import link_metrics

        base = link_metrics(pos, "jammer", jam, run.radio).fitness
        gain = (sol.fitness / base - 1) * 100
        log(f"[ga] static antenna: GA vs nulls at the jammer: +{gain.min():.0f} % to +{gain.max():.0f} %")
        np.savez(os.path.join(run_dir, "static_antenna.npz"), positions=pos.numpy(), jammer=jam.numpy(),
                 nulls=sol.nulls.numpy(), fitness=sol.fitness.numpy(), baseline=base.numpy())
        plots.ga_fitness(sol.ga.history, os.path.join(run_dir, "ga_fitness.png"), "GA fitness evolution: static antenna")
        return {"gain_pct_min": float(gain.min()), "gain_pct_max": float(gain.max())}
    if name == "static_formation":
        jam = torch.tensor(sp["jammers"])
        sol = static_formation(jam, None, run.radio, run.ga, generator=g, rule=run.rule,
                               optimise_nulls=bool(sp.get("optimise_nulls", True)))
        np.savez(os.path.join(run_dir, "static_formation.npz"), positions=sol.positions.numpy(), nulls=sol.nulls.numpy(),
                 fitness=sol.fitness.numpy(), jammer=jam.numpy())
        plots.ga_fitness(sol.ga.history, os.path.join(run_dir, "ga_fitness.png"), "GA fitness evolution: static formation")
        return {"fitness_mean": float(sol.fitness.mean())}
    if name == "progressing":
        starts, jam = load_paper_test_inputs(ds.default_test_inputs_path())
        prob = EpochProblem(starts, jam, run.rule, run.radio, geo)
        sol = progressing(prob, run.ga, generator=g, discrete=bool(sp.get("discrete")),
                          per_timeslot=bool(sp.get("per_timeslot")))
        np.savez(os.path.join(run_dir, "progressing.npz"), trajectory=sol.trajectory.numpy(), jammer=jam.numpy(),
                 fitness=sol.score.fitness.numpy(), feasible=sol.score.feasible.numpy())
        plots.ga_fitness(sol.ga.history, os.path.join(run_dir, "ga_fitness.png"),
                         f"GA fitness evolution: progressing swarm, rule {run.rule}")
        log(f"[ga] progressing swarm, rule {run.rule}: mean F {sol.score.fitness.double().mean():.3e}, "
            f"feasible {sol.score.feasible.double().mean() * 100:.1f} %")
        return {"fitness_mean": float(sol.score.fitness.double().mean())}
    if name == "mission":
        starts, jam = load_paper_test_inputs(ds.default_test_inputs_path())
        m = mission(starts[:10], jam[:10], float(sp.get("goal_x", 330.0)), run.rule, run.radio, geo, run.ga,
                    generator=g, max_epochs=int(sp.get("max_epochs", 20)))
        np.savez(os.path.join(run_dir, "mission.npz"), trajectory=m.trajectory.numpy(), fitness=m.fitness.numpy(),
                 epochs=m.epochs.numpy())
        plots.mission_path(m.trajectory[0].numpy(), int(m.epochs[0]), os.path.join(run_dir, "mission.png"), jam[0].numpy())
        return {"epochs_mean": float(m.epochs.double().mean()), "reached": bool(m.reached.all())}
    starts = sample_disc(4, generator=g)
    tgt = torch.tensor(sp.get("target", [-250.0, 300.0])).expand(4, 2)
    jam = torch.tensor(sp.get("jammer", [0.0, 500.0])).expand(4, 2)
    m = adaptive(starts, jam, tgt, run.rule, run.radio, geo, run.ga, generator=g, max_epochs=int(sp.get("max_epochs", 20)))
    np.savez(os.path.join(run_dir, "adaptive.npz"), trajectory=m.trajectory.numpy(), angle_deg=m.angle_deg.numpy(),
             epochs=m.epochs.numpy())
    plots.mission_path(m.trajectory[0].numpy(), int(m.epochs[0]), os.path.join(run_dir, "adaptive.png"), jam[0].numpy(),
                       tgt[0].numpy(), f"Adaptive Movement Model: rotation {float(m.angle_deg[0]):.1f} deg")
    return {"angle_deg": m.angle_deg.tolist(), "epochs": m.epochs.tolist()}


def _train_ppo(run: RunConfig, run_dir: str, log, small: bool, rule: int | None = None) -> dict:
    from .rl import train_ppo

    rule = run.rule if rule is None else rule
    p = run.algo_params if run.algo == "ppo" else {}
    ppo = run.ppo if (run.ppo is not None and not small) else None
    if ppo is None:
        from .rl import PPOConfig

        it = int(run.eval.get("small_ppo_iterations", 40))
        ppo = PPOConfig(iterations_fixed=it, iterations_random=it, logger="none", init_std=0.1, bc_epochs=20)
    n_envs = int(run.eval.get("small_ppo_envs", 1024)) if small else int(p.get("num_envs", 4096))
    # under torchrun (rsl-rl's multi-GPU mode) every rank steps its own environments on its GPU
    world, rank = int(os.environ.get("WORLD_SIZE", "1")), int(os.environ.get("RANK", "0"))
    device = run.device
    if world > 1:
        if not device.startswith("cuda"):
            raise ValueError(f"multi-GPU PPO (WORLD_SIZE={world}) needs device=cuda, got device={device!r}")
        device = f"cuda:{int(os.environ.get('LOCAL_RANK', '0'))}"
    env_cfg = EnvConfig(num_envs=n_envs, rule=rule, radio=run.radio.name, device=device, seed=run.seed + rank,
                        safety_layer=rule in list(p.get("safety_rules", DEFAULT_SAFETY_RULES)))
    bc = training_set(run, rule, log, small=small or None) if p.get("bc", True) else None
    log_dir = os.path.join(run_dir, f"ppo_rule{rule}") if rank == 0 else None  # rank 0 logs and saves
    res = train_ppo(env_cfg, ppo, bc_data=bc, log_dir=log_dir, bc_rows=int(p.get("bc_rows", 300_000)),
                    progress=lambda msg: log(f"[ppo] {msg}"))
    if log_dir is None:
        return {"rank": rank, "train_s": res.seconds}
    dest = artifact_paths(run, rule)["ppo"]
    os.makedirs(dest, exist_ok=True)
    for name in ("policy.pt", "history.json", "reward_curve.png", "model_final.pt"):
        shutil.copy2(os.path.join(log_dir, name), os.path.join(dest, name))
    return {"policy": os.path.join(dest, "policy.pt"), "train_s": res.seconds,
            "bc_loss": res.bc_losses[-1] if res.bc_losses else None}


# ----------------------------------------------------------------------------------------------
# evaluate


def _baseline_finals(run: RunConfig, prob: EpochProblem):
    g = torch.Generator().manual_seed(run.seed)
    t0 = time.perf_counter()
    if run.algo == "null_to_jammer":
        finals = null_to_jammer(prob).finals
    else:
        finals = random_finals(prob, generator=g, nulls="jammer").finals
    return finals, time.perf_counter() - t0


def _score_on_test(run, rule, learner, model, log) -> dict:
    test = test_set(run, rule, log)
    prob, ga_finals = test.to_problem(run.radio)
    finals, per = model.plan(prob.starts, prob.jammer, rule=rule)
    s = plan_metrics(prob, finals, reference_finals=ga_finals, seconds=per * prob.n_scenarios)["summary"]
    log(f"[{learner}] rule {rule} on the test set: mean F {s['fitness_mean']:.3e}, collisions {s['collision_pct']:.1f} %")
    return {"test_" + k: v for k, v in s.items()}


def _sl_model(run: RunConfig, learner: str, rule: int, log) -> SwarmRegressor:
    path = _model_path(run, learner, rule)
    if os.path.exists(path):
        return SwarmRegressor.load(path, expect_rule=rule)
    log(f"[{learner}] no trained model at {path}: fitting a small one on the shipped small data set (rule {rule})")
    model = SwarmRegressor(dataclasses.replace(SLConfig(learner=learner), device="cpu")).fit(
        training_set(run, rule, log, small=True))
    model.save(path)
    return model


def _ppo_policy(run: RunConfig, rule: int, out_dir: str, log):
    from .rl import load_policy

    path = os.path.join(artifact_paths(run, rule)["ppo"], "policy.pt")
    if not os.path.exists(path):
        log(f"[ppo] no trained policy at {path}: training a small one (BC on the small data set, "
            f"{run.eval.get('small_ppo_iterations', 40)} PPO iterations per phase, rule {rule})")
        _train_ppo(run, os.path.join(out_dir, "ppo_small"), log, small=True, rule=rule)
    return load_policy(path), os.path.join(os.path.dirname(path), "history.json")


def evaluate(run: RunConfig, log: Callable = print) -> dict:
    """Every algorithm of ``run.eval["algorithms"]`` on the test set under every rule of
    ``run.eval["rules"]``; writes the tables, samples and figures into ``run.out_dir``."""
    from . import plots
    from .rl import policy_finals

    radio.set_compile(run.compile)
    out_dir = run.out_dir
    os.makedirs(out_dir, exist_ok=True)
    rules = list(run.eval.get("rules", [1, 2, 3]))
    algos = list(run.eval.get("algorithms", ["ga", "knn", "rf", "xgb", "ppo", "random"]))
    repair = bool(run.eval.get("repair", True))
    rows, samples, examples = [], {}, {}
    for rule in rules:
        test = test_set(run, rule, log)
        prob, ga_finals = test.to_problem(run.radio)
        log(f"[eval] rule {rule}: {prob.n_scenarios} test rows")
        plans: dict[str, tuple[torch.Tensor, float]] = {}
        for algo in algos:
            if algo == "ga":
                per = test.meta.get("ga_seconds_per_run") or float("nan")
                plans["ga"] = (ga_finals, per)
            elif algo in ("knn", "rf", "xgb"):
                model = _sl_model(run, algo, rule, log)
                for rep in ([False, True] if repair and rule > 1 else [False]):  # rule 1 has nothing to repair
                    finals, per = model.plan(prob.starts, prob.jammer, rule=rule, repair=rep,
                                             min_separation=run.radio.min_separation_m)
                    plans[algo + ("+repair" if rep else "")] = (finals, per)
            elif algo == "ppo":
                policy, hist = _ppo_policy(run, rule, out_dir, log)
                finals, per = policy_finals(policy, prob, EnvConfig(rule=rule, radio=run.radio.name))
                plans["ppo"] = (finals, per)
                if repair and rule > 1:  # the same safety layer as the learners' (beyond the paper)
                    t0 = time.perf_counter()
                    fixed = repair_finals(prob.starts, finals, rule, prob.target_cell, run.radio.min_separation_m,
                                          timeslots=prob.geometry.timeslots, continuous=prob.continuous_rule3)
                    plans["ppo+repair"] = (fixed, per + (time.perf_counter() - t0) / prob.n_scenarios)
                if os.path.exists(hist) and run.eval.get("figures", True):
                    with open(hist) as f:
                        h = json.load(f)
                    plots.reward_curve(h["history"], os.path.join(out_dir, f"ppo_reward_rule{rule}.png"),
                                      h.get("steps_per_iteration", 1), h["ppo"].get("iterations_fixed"))
            else:
                r2 = dataclasses.replace(run, algo=algo)
                finals, sec = _baseline_finals(r2, prob)
                plans[algo] = (finals, sec / prob.n_scenarios)
        for name, (finals, per) in plans.items():
            m = plan_metrics(prob, finals, reference_finals=ga_finals, seconds=per * prob.n_scenarios)
            s = m["summary"]
            rows.append({"rule": rule, "algorithm": name, **{k: s[k] for k in COLUMNS[2:-1]}, "n": prob.n_scenarios})
            key = name.replace("+", "_")
            traj = interpolate(prob.starts, finals.to(prob.starts.dtype), prob.geometry.timeslots)
            samples[f"{key}_rule{rule}_trajectories"] = traj.numpy().astype(np.float32)
            samples[f"{key}_rule{rule}_jammer"] = prob.jammer.numpy().astype(np.float32)
            samples[f"{key}_rule{rule}_fitness"] = m["fitness"]
            examples.setdefault(rule, {})[name] = (traj[0].numpy(), prob.jammer[0].numpy(), float(m["fitness"][0]),
                                                   bool(m["collision"][0]))
            log(f"[eval] rule {rule} {name:<12} F {s['fitness_mean']:.3e}  C_avg {s['c_avg_mean']:.3e}  "
                f"C_min {s['c_min_mean']:.3e}  collisions {s['collision_pct']:5.1f} %  MED {s['med_m']:.1f} m")
    _write_tables(rows, out_dir)
    np.savez_compressed(os.path.join(out_dir, "samples.npz"), **samples)
    figures = []
    if run.eval.get("figures", True):
        figures.append(plots.radiation_pattern(os.path.join(out_dir, "radiation_pattern.png")))
        for rule, ex in examples.items():
            figures.append(plots.trajectories(ex, os.path.join(out_dir, f"trajectories_rule{rule}.png"),
                                              title=f"One test scene, every algorithm, rule {rule}"))
        figures += _scenario_figures(run, out_dir, log)
    log(f"[eval] wrote {os.path.join(out_dir, 'comparison.csv')}, comparison.md, samples.npz and {len(figures)} figures")
    return {"rows": rows, "figures": figures}


def _write_tables(rows: list[dict], out_dir: str) -> None:
    with open(os.path.join(out_dir, "comparison.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)

    def fmt(v):
        if isinstance(v, float):
            return "nan" if v != v else (f"{v:.3g}" if abs(v) < 1e4 and abs(v) >= 1e-2 or v == 0 else f"{v:.2e}")
        return str(v)

    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(fmt(r[c]) for c in COLUMNS) + " |" for r in rows]
    with open(os.path.join(out_dir, "comparison.md"), "w") as f:
        f.write("\n".join(lines) + "\n")


def _scenario_figures(run: RunConfig, out_dir: str, log) -> list[str]:
    """GA fitness evolution, a multi-epoch mission and an adaptive-movement path (small GA runs)."""
    from . import plots
    from .ga import GAConfig

    g = torch.Generator().manual_seed(run.seed)
    starts, jam = load_paper_test_inputs(run.eval.get("test_inputs") or ds.default_test_inputs_path())
    k = min(20, starts.shape[0])
    prob = EpochProblem(starts[:k], jam[:k], 2, run.radio, GeometryConfig())
    sol = progressing(prob, GAConfig(), generator=g)
    figs = [plots.ga_fitness(sol.ga.history, os.path.join(out_dir, "ga_fitness.png"),
                             f"GA fitness evolution (progressing swarm, rule 2, {k} test scenes)")]
    small = GAConfig(population=30, generations=20)
    m = mission(starts[:1], jam[:1], 330.0, 2, run.radio, GeometryConfig(), small, generator=g)
    figs.append(plots.mission_path(m.trajectory[0].numpy(), int(m.epochs[0]), os.path.join(out_dir, "mission.png"),
                                   jam[0].numpy(), title=f"Multi-epoch mission, rule 2: {int(m.epochs[0])} epochs"))
    s = sample_disc(1, generator=g)
    tgt, j = torch.tensor([[-250.0, 300.0]]), torch.tensor([[0.0, 500.0]])
    a = adaptive(s, j, tgt, 2, run.radio, GeometryConfig(), small, generator=g)
    figs.append(plots.mission_path(a.trajectory[0].numpy(), int(a.epochs[0]), os.path.join(out_dir, "adaptive.png"), j[0].numpy(),
                                   tgt[0].numpy(), f"Adaptive Movement Model: target at {tgt[0].tolist()}, "
                                   f"rotation {float(a.angle_deg[0]):.1f} deg, {int(a.epochs[0])} epochs"))
    return figs
