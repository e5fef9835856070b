"""Throughput when other uavswarm processes share the cores (a parallel sweep, CI, a shared node).

Starts K background processes that step a 1,024-environment RslRlVecEnv without pause, then runs
``benchmarks/env.py --quick --devices cpu --no-compile`` beside them and reports its env steps/s
at 1, 64 and 1,024 environments, for each thread policy:

- ``auto``: uavswarm's default (``uavswarm.threads``): the usable cores divided among the live
  uavswarm processes, every process included;
- ``cores``: every process runs as many torch threads as there are cores (torch's own default,
  what uavswarm did before it had a policy).

The check of the thread policy: with K = 2, the 1,024-environment throughput stays at least 2x
the 64-environment one under ``auto`` (it collapses under ``cores``). One command:
``python benchmarks/contention.py`` (about a minute); a JSON line last.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

STEPPER = """
import sys, time, torch
import uavswarm
from uavswarm.learning.env import EnvConfig, RslRlVecEnv
env = RslRlVecEnv(EnvConfig(num_envs=1024, seed=int(sys.argv[2])))
a = torch.zeros(1024, env.num_actions)
open(sys.argv[1], "w").write("ready")
t_end = time.time() + float(sys.argv[3])
while time.time() < t_end:
    env.step(a)
"""


def run_policy(policy: str, k: int, budget_s: float) -> dict:
    from uavswarm.threads import usable_cores

    env = {**os.environ, "PYTHONPATH": ROOT}
    env["UAVSWARM_THREADS"] = str(usable_cores()) if policy == "cores" else "auto"
    env.pop("OMP_NUM_THREADS", None)
    procs, ready = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(k):
            flag = os.path.join(tmp, f"ready{i}")
            ready.append(flag)
            procs.append(subprocess.Popen([sys.executable, "-c", STEPPER, flag, str(i), str(budget_s)], env=env))
        try:
            t0 = time.time()
            while not all(os.path.exists(f) for f in ready):
                if time.time() - t0 > 120:
                    raise RuntimeError("the background environments did not start within 120 s")
                time.sleep(0.2)
            time.sleep(1.5)  # past the thread policy's once-a-second re-check
            args = [
                sys.executable,
                os.path.join(ROOT, "benchmarks", "env.py"),
                "--quick",
                "--devices",
                "cpu",
                "--no-compile",
                "--threads",
                "auto" if policy == "auto" else env["UAVSWARM_THREADS"],
            ]
            out = subprocess.run(args, env=env, capture_output=True, text=True, timeout=budget_s, check=True).stdout
        finally:
            for p in procs:
                p.kill()
                p.wait()
    return json.loads(out.strip().splitlines()[-1])


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--others", type=int, default=2, help="background uavswarm environments")
    ap.add_argument("--policies", default="auto,cores")
    ap.add_argument("--budget", type=float, default=600.0, help="seconds allowed per policy")
    args = ap.parse_args(argv)
    print(
        f"uavswarm throughput beside {args.others} other uavswarm environments stepping 1,024 envs each "
        f"({os.cpu_count()} cores)"
    )
    print(f"{'policy':<8}{'threads':>8}{'1 env':>12}{'64 envs':>12}{'1,024 envs':>12}{'1024/64':>9}")
    out = {"others": args.others, "cores": os.cpu_count(), "policies": {}}
    for policy in args.policies.split(","):
        r = run_policy(policy, args.others, args.budget)
        rates = r["env_steps_per_s"]
        ratio = rates["cpu_1024"] / rates["cpu_64"]
        out["policies"][policy] = {"threads": r["threads"], "env_steps_per_s": rates, "ratio_1024_64": ratio}
        print(
            f"{policy:<8}{r['threads']:>8}{rates['cpu_1']:>12,.0f}{rates['cpu_64']:>12,.0f}"
            f"{rates['cpu_1024']:>12,.0f}{ratio:>9.1f}",
            flush=True,
        )
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
