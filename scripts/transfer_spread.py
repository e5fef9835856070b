"""How tightly the agents gather a swarm of 16 under rule 1: per observation of the size transfer
(``docs_agents.POSITIONS``), the 8-UAV MAPPO policy of swarm8_patrol and the policy trained at 16,
flown on the 16-UAV world's test scenes; the mean F and the finals' mean distance to their
centroid (m), per timeslot.

    python scripts/transfer_spread.py            # every observation of the size table
    python scripts/transfer_spread.py --rule 2

It flies the shipped policies (assets/ppo) and trains nothing; a variant without one is named and
skipped.
"""

from __future__ import annotations

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import docs_agents as da  # noqa: E402  (the size table's worlds and observations)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rule", type=int, default=1, choices=(1, 2, 3))
    args = ap.parse_args(argv)
    from uavswarm._io import ArtifactError
    from uavswarm.problems.epoch import score_trajectories
    from uavswarm.workflows import registry
    from uavswarm.workflows.envs import compose
    from uavswarm.workflows.scenarios.world import problems

    size = da.SIZE.format(n=16).split()
    print("| observation | policy | mean F | spread per timeslot (m) |")
    print("|---|---|---:|---|")
    for tail, obs in da.POSITIONS.items():
        for who, extra in (("trained at 16", []), ("the 8-UAV policy", ["algo.transfer_from=swarm8_patrol"])):
            run = compose(*size, "algo=mappo", *obs, *extra, f"rule={args.rule}")
            prob = problems(run, args.rule)
            try:
                plans = registry.algorithm("mappo").function("plan_problem")(run, prob)
            except ArtifactError as e:
                print(f"[transfer_spread] {da.OBSERVATIONS[tail]}: {e}", file=sys.stderr)
                continue
            if plans is None:
                print(f"[transfer_spread] {da.OBSERVATIONS[tail]}: no policy trained at 16", file=sys.stderr)
                continue
            (plan,) = plans.values()
            traj = plan.trajectory.to(prob.starts.dtype)
            nulls = None if plan.nulls is None else plan.nulls.unsqueeze(1)
            f = score_trajectories(prob, traj.unsqueeze(1), nulls=nulls).fitness.double().mean()
            per = ", ".join(f"{v:.1f}" for v in da.spread(traj.double().cpu().numpy()))
            print(f"| {da.OBSERVATIONS[tail]} | {who} | {float(f):.3e} | {per} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
