"""The per-agent task's throughput, and stable-baselines3 on the batched core against the single env.

    python benchmarks/agents.py            # agent-steps/s at N = 8, 32, 64 and E = 1,024 / 16,384;
                                           # SB3's steps/s on sb3_vec_env against gym.make's single env
    python benchmarks/agents.py --quick    # N = 8, 32 and E = 256 / 1,024 (CI smoke run)

**Agent-steps/s**: one step of the per-agent task (``EnvConfig(mode="agents")``, rule 3, the closed
loop's safety layer on) is E N agent-steps: the agents' actions, the corrected step, the team's
reward and every agent's next observation. Random actions in [-1, 1]. N = 8 is the ``swarm8``
world; N = 32 and 64 draw their starts by sequential addition (``start_sampler=sequential``: exact
rejection cannot place them in the plane) and N = 64 flies at 25 m/s (its scaled cells are out of
reach at 20). The same-run reference is PettingZoo's ``ParallelEnv`` (``uavswarm.parallel_env``):
one scene at a time, as a per-scene loop would step it.

**SB3**: environment steps/s of the centralised epoch task (the paper's world, rule 2) through
``uavswarm.sb3_vec_env(num_envs=1024)`` against SB3's ``DummyVecEnv`` over 8 copies of
``gym.make("UAVSwarm-v0")`` (the path SB3 users had), both with random actions; then SB3's PPO
learning on each, steps/s with learning included. Prints a table, then one JSON line.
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
sys.path.insert(0, ROOT)
os.environ.setdefault("WANDB_MODE", "disabled")

import uavswarm  # noqa: E402
from uavswarm import set_threads  # noqa: E402
from uavswarm.learning.env import EnvConfig, SwarmEnvCore  # noqa: E402
from uavswarm.physics.geometry import GeometryConfig  # noqa: E402
from uavswarm.problems.worlds import WorldConfig  # noqa: E402


def _world(n: int) -> tuple[WorldConfig, GeometryConfig]:
    w = WorldConfig(label=f"swarm{n}", n_uavs=n, start_sampler="uniform" if n <= 8 else "sequential")
    return w, GeometryConfig(max_speed_mps=25.0 if n > 32 else 20.0)


def agent_rate(n: int, e: int, min_s: float = 1.0) -> float:
    """Agent-steps/s of the per-agent task, E swarms of N (see the module docstring)."""
    w, g = _world(n)
    core = SwarmEnvCore(EnvConfig(num_envs=e, mode="agents", world=w, geometry=g, rule=3, safety_layer=True))
    gen = torch.Generator().manual_seed(0)
    steps, t0 = 0, None
    while True:
        a = torch.rand(e, *core.action_shape, generator=gen) * 2 - 1
        _, term, trunc, _ = core.step(a)
        core.reset((term | trunc).nonzero().squeeze(-1))
        core.observations()
        if t0 is None:  # the first step warms up
            t0 = time.perf_counter()
            continue
        steps += 1
        if time.perf_counter() - t0 >= min_s and steps >= 2:
            return steps * e * n / (time.perf_counter() - t0)


def reference_rate(n: int, min_s: float = 1.0) -> float:
    """Agent-steps/s of PettingZoo's ParallelEnv: one scene at a time."""
    w, g = _world(n)
    env = uavswarm.parallel_env(scenario=w, rule=3, geometry=g, seed=0)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < min_s or steps < 5:
        if not env.agents:
            env.reset()
        env.step({a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents})
        steps += 1
    return steps * n / (time.perf_counter() - t0)


def sb3_rates(learn_steps: int, single_steps: int, vec_envs: int, min_s: float = 1.0) -> dict:
    """Steps/s of the batched SB3 VecEnv and of DummyVecEnv over gym.make's single env: random
    actions, then SB3's PPO learning ``learn_steps`` steps on the first, ``single_steps`` on the second."""
    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import DummyVecEnv

    def stepping(env) -> float:
        env.reset()
        rng = np.random.default_rng(0)
        steps, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < min_s or steps < 3:
            env.step(rng.uniform(-1, 1, (env.num_envs, *env.action_space.shape)).astype(np.float32))
            steps += env.num_envs
        return steps / (time.perf_counter() - t0)

    def learning(env, n_steps: int, total: int) -> float:
        model = PPO("MlpPolicy", env, n_steps=n_steps, batch_size=min(4096, n_steps * env.num_envs), n_epochs=4, seed=0)
        model.set_logger(Logger(None, []))  # SB3's default logger makes a folder in the temp dir per run
        t0 = time.perf_counter()
        model.learn(total)
        return model.num_timesteps / (time.perf_counter() - t0)

    batched = uavswarm.sb3_vec_env(num_envs=vec_envs, scenario="paper", rule=2)
    single = DummyVecEnv([lambda: gym.make("UAVSwarm-v0", rule=2, safety_layer=True) for _ in range(8)])
    return {
        "vec_env_steps_per_s": stepping(batched),
        "single_env_steps_per_s": stepping(single),
        "ppo_vec_env_steps_per_s": learning(batched, max(1, 4096 // vec_envs), learn_steps),
        "ppo_single_env_steps_per_s": learning(single, max(1, single_steps // 8), single_steps),
    }


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="small sizes (a smoke run)")
    ap.add_argument("--threads", type=int, default=None, help="torch threads (default: the cores)")
    ap.add_argument("--sizes", type=int, nargs="+", default=None, help="swarm sizes N (default 8 32 64)")
    ap.add_argument("--batches", type=int, nargs="+", default=None, help="swarms E (default 1024 16384)")
    ap.add_argument("--max-agents", type=int, default=None, help="skip the cases with more than E N agents")
    args = ap.parse_args(argv)
    set_threads(args.threads or os.cpu_count())
    sizes = args.sizes or ([8, 32] if args.quick else [8, 32, 64])
    batches = args.batches or ([256, 1024] if args.quick else [1024, 16384])
    machine = f"{platform.machine()}, {os.cpu_count()} cores, torch {torch.__version__}"
    print(f"uavswarm per-agent task (rule 3, safety layer on); machine: {machine}")
    rows = []
    print(f"{'N':>4} {'E':>7} {'agent-steps/s':>15} {'ParallelEnv ref':>16} {'ratio':>8}")
    for n in sizes:
        ref = reference_rate(n)
        for e in batches:
            if args.max_agents is not None and e * n > args.max_agents:
                print(f"{n:>4} {e:>7} {'skipped (--max-agents)':>15}")
                continue
            r = agent_rate(n, e)
            rows.append({"n_uavs": n, "num_envs": e, "agent_steps_per_s": r, "reference_agent_steps_per_s": ref})
            print(f"{n:>4} {e:>7} {r:>15,.0f} {ref:>16,.0f} {r / ref:>7.0f}x")
    out = {"machine": machine, "agents": rows}
    try:
        sb3 = sb3_rates(4096 if args.quick else 65536, 256 if args.quick else 2048, 256 if args.quick else 1024)
    except ImportError:
        print("stable-baselines3 is not installed (pip install uavswarm[sb3]): its part is skipped")
    else:
        out["sb3"] = sb3
        vec, one = sb3["vec_env_steps_per_s"], sb3["single_env_steps_per_s"]
        learn_vec, learn_one = sb3["ppo_vec_env_steps_per_s"], sb3["ppo_single_env_steps_per_s"]
        print(
            f"SB3: sb3_vec_env {vec:,.0f} steps/s against gym.make's single env {one:,.0f} ({vec / one:.0f}x); "
            f"PPO learning {learn_vec:,.0f} against {learn_one:,.0f} steps/s"
        )
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
