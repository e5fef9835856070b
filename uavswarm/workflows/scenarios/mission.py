"""scenario=mission: epochs chained along +x until the swarm's centroid reaches the goal."""

from __future__ import annotations

import os
from dataclasses import dataclass

from uavswarm._checks import require_ints
from uavswarm.planners.scenarios import mission
from uavswarm.workflows.artifacts import planner_of
from uavswarm.workflows.scenarios import generator, paper_evaluation, save_npz, test_inputs


@dataclass(frozen=True)
class Params:
    #: the mission ends when the swarm's centroid x reaches it (m)
    goal_x: float = 330.0
    max_epochs: int = 20
    #: how many of the test inputs fly the mission
    swarms: int = 10

    def __post_init__(self) -> None:
        require_ints(self, ("max_epochs", "swarms"))


def run(run, run_dir: str, log) -> dict:
    from uavswarm.problems import plots

    sp = run.scenario_params
    starts, jam = test_inputs(run)
    k = min(sp.swarms, starts.shape[0])
    m = mission(
        starts[:k],
        jam[:k],
        sp.goal_x,
        run.rule,
        run.radio,
        run.geometry,
        planner_of(run, run.algo, run.rule),
        generator=generator(run),
        max_epochs=sp.max_epochs,
        dtype=run.dtype,
        continuous_rule3=run.continuous_rule3,
        links=run.links,
    )
    save_npz(
        os.path.join(run_dir, "mission.npz"),
        trajectory=m.trajectory.numpy(),
        fitness=m.fitness.numpy(),
        epochs=m.epochs.numpy(),
    )
    plots.mission_path(m.trajectory[0].numpy(), int(m.epochs[0]), os.path.join(run_dir, "mission.png"), jam[0].numpy())
    log(
        f"[{run.algo}] mission, rule {run.rule}: {float(m.epochs.double().mean()):.1f} epochs on average, "
        f"{int(m.reached.sum())}/{k} reached the goal"
    )
    return {"epochs_mean": float(m.epochs.double().mean()), "reached": bool(m.reached.all())}


evaluate = paper_evaluation
