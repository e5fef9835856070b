"""The closed loop's safety layer: what each part does, measured on the same steps.

    python benchmarks/safety.py            # 2,000 episodes per case
    python benchmarks/safety.py --quick    # 200 (CI smoke run)

The layer (``uavswarm.physics.geometry.safety.safe_step``) pulls the wanted positions into the
rule's envelope, pushes breaking pairs apart, then backtracks toward a safe fallback (rule 3: the
swarm translated as one; rule 2: the reference finals). Here every step of episodes flown by the
layer is also corrected by each alternative, from the same state and the same wanted step:

- ``the envelope only``: the rule's envelope (rule 3: the moving cell; rule 2: the corridor and the
  reference finals' reach) and the speed limit, no pair kept apart: the part of the deviation that
  the collision rule does not cause;
- ``backtracking alone`` (``project=False``): each UAV in a breaking pair halves its move beyond
  the fallback, then gives it up, as a conservative-advancement scheme would;
- ``projection + backtracking (the layer)``: pairs pushed apart first, an iterative pairwise
  projection as position-based dynamics or a relaxed CBF projection does, then the backtracking;
- ``projection alone`` (``backtrack=False``): the projection with no guarantee.

Per variant: the share of steps that still break the rule (by the project's check; rule 2: of the
epochs' last steps, where it binds), the mean distance between the corrected and the wanted
position per UAV-step (m: how much of the action the layer takes away), and milliseconds per step
of E swarms. Actions:

- ``random``: uniform random;
- ``centroid``: every UAV steered at the swarm's centroid (an adversary);
- ``plan+1m``, ``plan+4m``: a plan's next point with Gaussian noise of 1 m or 4 m per coordinate,
  as a policy that imitates a planner flies. The plan is a linear blend whose nearest pairs end on
  the 20 m boundary, as the planners' plans do: the start formation contracted about its centroid
  until its nearest pair is 20 m apart, moved into the target cell.

Rules 2 and 3, the paper's 4 UAVs and the 8-UAV world. Prints a table, then one JSON line.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time

import torch

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from uavswarm import set_threads  # noqa: E402
from uavswarm.learning.env import EnvConfig, SwarmEnvCore  # noqa: E402
from uavswarm.physics.geometry import check_collisions  # noqa: E402
from uavswarm.physics.geometry.safety import safe_step, step_envelope  # noqa: E402
from uavswarm.problems.worlds import WorldConfig  # noqa: E402

VARIANTS = {
    "the envelope only": {"rule": 1},
    "backtracking alone": {"project": False},
    "projection + backtracking (the layer)": {},
    "projection alone": {"backtrack": False},
}

#: the actions of each kind (see the module docstring): plan kinds -> their noise, m
PLAN_NOISE = {"plan+1m": 1.0, "plan+4m": 4.0}
KINDS = ("random", "centroid", *PLAN_NOISE)


def boundary_plan(core) -> torch.Tensor:
    """Each episode's plan finals [E, N, D]: its start formation contracted about its centroid
    until the nearest pair is the rule's separation apart (a formation already closer stays), moved
    into the target cell by the corridor shift."""
    starts, sep = core.starts.clone(), core.radio.min_separation_m
    nearest = check_collisions(starts.unsqueeze(1), 2, sep).min_distance  # [E]
    scale = (sep / nearest).clamp_max(1.0).view(-1, 1, 1)
    centre = starts.mean(1, keepdim=True)
    finals = centre + scale * (starts - centre)
    finals[..., 0] += core.geometry.corridor_shift_m
    return finals


def measure(world, rule: int, kind: str, episodes: int) -> dict:
    core = SwarmEnvCore(EnvConfig(num_envs=episodes, mode="timeslot", rule=rule, world=world, safety_layer=True))
    g, gen = core.geometry, torch.Generator().manual_seed(0)
    sep = core.radio.min_separation_m
    stats = {v: {"broken": 0, "dev": 0.0, "s": 0.0} for v in VARIANTS}
    steps = checked = 0
    for _ in range(core.max_episode_length):
        old = core.pos.clone()
        if kind == "random":
            a = torch.rand(episodes, core.num_actions, generator=gen) * 2 - 1
        elif kind == "centroid":
            a = ((old.mean(1, keepdim=True) - old) / g.max_step_m * 3).clamp(-1, 1).reshape(episodes, -1)
        else:  # the epoch's plan's next point, with noise
            reached = (core.t % core.steps_per_epoch + 1).view(-1, 1, 1).to(old.dtype)
            point = core.starts + (boundary_plan(core) - core.starts) * reached / core.steps_per_epoch
            noise = PLAN_NOISE[kind] * torch.randn(old.shape, generator=gen)
            a = ((point + noise - old) / g.max_step_m).clamp(-1, 1).reshape(episodes, -1)
        disp = a.view(episodes, core.n, -1) * g.max_step_m
        disp = disp * torch.clamp_max(
            g.max_step_m / torch.linalg.vector_norm(disp, dim=-1, keepdim=True).clamp_min(1e-9), 1.0
        )
        wanted = old + disp
        low, high, ref, left = step_envelope(
            g, rule, core.t % core.steps_per_epoch + 1, core.corridor_shift(), core.starts
        )
        for name, kw in VARIANTS.items():
            t0 = time.perf_counter()
            kw = {"rule": rule, **kw}
            r = kw.pop("rule")
            if r == 1 and rule == 3:  # the cell and the speed limit: rule 3's moving cell, no pairs
                r, kw = 3, {"iterations": 0, "backtrack": False}
            new = safe_step(old, wanted, r, low, high, g.max_step_m, sep, reference=ref, remaining=left, **kw).positions
            stats[name]["s"] += time.perf_counter() - t0
            broken = check_collisions(torch.stack([old, new], 1), rule, sep).violated
            if rule == 2:  # the rule binds at the epoch's end only
                broken &= left == 0
            stats[name]["broken"] += int(broken.sum())
            stats[name]["dev"] += float(torch.linalg.vector_norm(new - wanted, dim=-1).mean())
        core.step(a)
        steps += 1
        checked += episodes if rule == 3 else int((left == 0).sum())
    return {
        name: {
            "broken_pct": 100.0 * s["broken"] / checked,
            "mean_deviation_m": s["dev"] / steps,
            "ms_per_step": 1000.0 * s["s"] / steps,
        }
        for name, s in stats.items()
    }


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="200 episodes per case (a smoke run)")
    ap.add_argument("--episodes", type=int, default=None, help="episodes per case (default 2,000; --quick 200)")
    ap.add_argument("--threads", type=int, default=None)
    args = ap.parse_args(argv)
    set_threads(args.threads or os.cpu_count())
    episodes = args.episodes or (200 if args.quick else 2000)
    machine = f"{platform.machine()}, {os.cpu_count()} cores, torch {torch.__version__}"
    print(f"the closed loop's safety layer, {episodes} episodes per case; machine: {machine}")
    print(f"{'world':>7} {'rule':>4} {'actions':>9} {'variant':>38} {'broken %':>9} {'deviation m':>12} {'ms/step':>8}")
    rows = []
    for wname, world in (("paper", None), ("swarm8", WorldConfig(n_uavs=8))):
        for rule in (2, 3):
            for kind in KINDS:
                for name, r in measure(world, rule, kind, episodes).items():
                    rows.append({"world": wname, "rule": rule, "actions": kind, "variant": name, **r})
                    print(
                        f"{wname:>7} {rule:>4} {kind:>9} {name:>38} {r['broken_pct']:>9.2f} "
                        f"{r['mean_deviation_m']:>12.2f} {r['ms_per_step']:>8.2f}"
                    )
    out = {"machine": machine, "episodes": episodes, "rows": rows}
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
