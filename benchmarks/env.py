"""Environment and PPO throughput, and PPO's time to quality.

    python benchmarks/env.py                  # env steps/s for 1 .. 65,536 envs (eager and compiled
                                              # kernel), PPO steps/s at 4,096 envs
    python benchmarks/env.py --quality 600    # also: wall clock until the rule-2 policy reaches 90 % of
                                              # the GA's mean log10 fitness on the test set, 0 % collisions
    python benchmarks/env.py --quick          # small sizes, eager only (CI smoke run)

Epoch mode: one step = one decision of one swarm, scoring its 6-timeslot plan (plus the next
episode's reset and observation), through rsl-rl's ``VecEnv.step``. "compiled" runs the radio
kernel through ``torch.compile`` (``uavswarm.physics.radio.set_compile``; the first call per batch width
compiles for several seconds, excluded from the timing). The simple reference is the same step
written per environment in plain Python (``benchmarks/reference.epoch_env_step``), timed in the
same run. PPO steps/s counts environment steps per second of wall clock with learning included,
at the default ``PPOConfig``. The time-to-quality run warm-starts PPO by behaviour cloning on the
full discrete data set when it exists at ``artifacts/datasets/discrete_rule2_standard.npz`` (else
the shipped small set) and evaluates the deterministic policy on the continuous test set (the
authors' 100 inputs x 24 orderings) every few iterations. Prints a table, then one JSON line.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import platform
import sys
import time

import numpy as np
import torch

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
os.environ.setdefault("WANDB_MODE", "disabled")

from benchmarks import reference  # noqa: E402
from uavswarm import set_threads  # noqa: E402
from uavswarm.learning import datasets as ds  # noqa: E402
from uavswarm.learning.env import EnvConfig, RslRlVecEnv  # noqa: E402
from uavswarm.learning.rl import PPOConfig, bc_targets, behaviour_clone, check_warm_start, make_runner, policy_finals  # noqa: E402
from uavswarm.physics import radio  # noqa: E402
from uavswarm.problems.metrics import plan_metrics  # noqa: E402
from uavswarm.workflows import artifacts  # noqa: E402
from uavswarm.workflows.artifacts import shipped_dataset  # noqa: E402
from uavswarm.workflows.config import RunConfig  # noqa: E402


def env_rate(n_envs: int, device: str, repeats: int = 5) -> float:
    env = RslRlVecEnv(EnvConfig(num_envs=n_envs, device=device))
    a = torch.rand(n_envs, env.num_actions, device=device) * 2 - 1
    env.step(a)  # warm-up (and, compiled, the compilation)
    env.step(a)
    best = float("inf")
    for _ in range(repeats):
        if device == "cuda":
            torch.cuda.synchronize()
        t0 = time.perf_counter()
        env.step(a)
        if device == "cuda":
            torch.cuda.synchronize()
        best = min(best, time.perf_counter() - t0)
    return n_envs / best


def reference_rate(n_envs: int = 100, seed: int = 0) -> float:
    """Steps/s of the per-environment Python step (same work: 6 timeslots, reset, observation)."""
    import random

    rng = random.Random(seed)
    cfg = radio.RadioConfig.preset("standard")
    starts = [[(10.0, 10.0), (10.0, 50.0), (50.0, 10.0), (50.0, 50.0)] for _ in range(n_envs)]
    jams = [(rng.uniform(0, 120), 500.0) for _ in range(n_envs)]
    acts = [[rng.uniform(-1, 1) for _ in range(8)] for _ in range(n_envs)]
    t0 = time.perf_counter()
    for i in range(n_envs):
        _, starts[i], jams[i], _ = reference.epoch_env_step(starts[i], jams[i], acts[i], cfg, rng)
    return n_envs / (time.perf_counter() - t0)


def quiet_runner(env, cfg):
    """rsl-rl's runner, without its printout of the networks (it would split the table)."""
    with contextlib.redirect_stdout(io.StringIO()):
        return make_runner(env, cfg)


def ppo_rate(n_envs: int, device: str, iterations: int, cfg: PPOConfig | None = None) -> float:
    env = RslRlVecEnv(EnvConfig(num_envs=n_envs, device=device))
    cfg = cfg or PPOConfig(logger="none")
    runner = quiet_runner(env, cfg)
    runner.learn(1)  # warm-up
    t0 = time.perf_counter()
    runner.learn(iterations)
    return iterations * cfg.num_steps_per_env * n_envs / (time.perf_counter() - t0)


def time_to_quality(
    budget_s: float, device: str, n_envs: int = 4096, eval_every: int = 5, cfg: PPOConfig | None = None
) -> dict:
    rule = 2
    run = RunConfig(rule=rule, artifacts_dir=os.path.join(ROOT, "artifacts"))
    test = ds.load(shipped_dataset("continuous", rule))
    full = artifacts.dataset_path(run, artifacts.dataset_spec(run, rule, "discrete"))
    train = ds.load(full if os.path.exists(full) else shipped_dataset("discrete", rule, small=True))
    prob, _ = test.to_problem()
    ga_log = float(np.log10(1 + np.asarray(test.fitness)).mean())
    goal = 0.9 * ga_log
    env_cfg = EnvConfig(num_envs=n_envs, rule=rule, device=device)
    cfg = cfg or PPOConfig(logger="none")
    t0 = time.perf_counter()
    env = RslRlVecEnv(env_cfg)
    runner = quiet_runner(env, cfg)
    obs, actions = bc_targets(train, env.core, max_rows=300_000)
    losses = behaviour_clone(runner.alg.actor, obs, actions, epochs=cfg.bc_epochs, lr=cfg.bc_lr, batch=cfg.bc_batch)
    check_warm_start(runner, obs, actions, losses[-1])
    curve, reached, it = [], None, 0
    while True:
        policy = runner.get_inference_policy(device=device)
        finals, _ = policy_finals(policy, prob, env_cfg)
        s = plan_metrics(prob, finals.cpu())["summary"]
        elapsed = time.perf_counter() - t0
        curve.append((it, elapsed, s["log10_fitness_mean"], s["collision_pct"]))
        print(
            f"  it {it:4d}  {elapsed:7.1f}s  mean log10(1+F) {s['log10_fitness_mean']:.3f} "
            f"(goal {goal:.3f})  collisions {s['collision_pct']:.2f} %",
            flush=True,
        )
        if s["log10_fitness_mean"] >= goal and s["collision_pct"] == 0.0:
            reached = elapsed
            break
        if elapsed > budget_s:
            break
        runner.alg.train_mode()
        runner.learn(eval_every)
        it += eval_every
    return {
        "goal_log10": goal,
        "ga_log10": ga_log,
        "reached_s": reached,
        "budget_s": budget_s,
        "curve": curve,
        "bc_rows": int(actions.shape[0]),
        "bc_loss": [losses[0], losses[-1]],
    }


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--quality", type=float, default=0.0, help="time-to-quality budget in seconds (0: skip)")
    ap.add_argument("--devices", default="auto")
    ap.add_argument("--no-compile", action="store_true", help="skip the compiled-kernel rows")
    ap.add_argument("--threads", default="auto", help="torch threads: auto (uavswarm.threads) or an int")
    args = ap.parse_args(argv)
    threads = set_threads(args.threads)
    devices = (
        ["cpu"] + (["cuda"] if torch.cuda.is_available() else []) if args.devices == "auto" else args.devices.split(",")
    )
    sizes = [1, 64, 1024] if args.quick else [1, 64, 1024, 4096, 16384, 65536]
    kernels = ["eager"] if args.quick or args.no_compile else ["eager", "compiled"]
    machine = f"{platform.machine()}, {os.cpu_count()} cores, torch {torch.__version__}"
    ref = reference_rate(30 if args.quick else 200)
    print(f"uavswarm environment (epoch mode, rule 2, 6 timeslots per step); machine: {machine}")
    print(f"per-environment Python reference: {ref:,.0f} steps/s")
    print(f"{'device':<8}{'kernel':<10}{'envs':>8}{'env steps/s':>16}{'x reference':>14}")
    print(f"torch threads: {threads} ({args.threads})")
    out = {
        "machine": machine,
        "threads": threads,
        "reference_steps_per_s": ref,
        "env_steps_per_s": {},
        "ppo_steps_per_s": {},
    }
    for dev in devices:
        if dev == "cuda":
            out["gpu"] = torch.cuda.get_device_name()
        n_ppo = 256 if args.quick else 4096
        # eager rows, eager PPO and time to quality first (measured here: eager PPO run after the
        # compiled rows in the same process was about 20 % slower)
        for kernel in kernels:
            radio.set_compile(kernel == "compiled")
            key = (lambda n: f"{dev}_{n}") if kernel == "eager" else (lambda n: f"{dev}_compiled_{n}")
            try:
                for n in sizes:
                    r = env_rate(n, dev)
                    out["env_steps_per_s"][key(n)] = r
                    print(f"{dev:<8}{kernel:<10}{n:>8}{r:>16,.0f}{r / ref:>14,.0f}", flush=True)
                r = ppo_rate(n_ppo, dev, 2 if args.quick else 10)
                out["ppo_steps_per_s"][key(n_ppo)] = r
                print(f"{dev:<8}{kernel:<10}{n_ppo:>8}{r:>16,.0f}  PPO steps/s, learning included", flush=True)
                if kernel == "eager" and args.quality > 0 and dev == devices[-1]:
                    print(f"time to quality (rule 2, budget {args.quality:.0f} s):")
                    q = time_to_quality(args.quality, dev)
                    out["time_to_quality"] = q
                    print(
                        f"reached: {q['reached_s']:.1f} s"
                        if q["reached_s"]
                        else f"not reached within {args.quality:.0f} s"
                    )
            finally:
                radio.set_compile(False)
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
