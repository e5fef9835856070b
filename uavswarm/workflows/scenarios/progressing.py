"""scenario=progressing: one epoch from the start to the target cell, on the test inputs."""

from __future__ import annotations

import os
from dataclasses import dataclass

from uavswarm.planners.scenarios import progressing
from uavswarm.problems.epoch import EpochProblem
from uavswarm.workflows.artifacts import planner_of
from uavswarm.workflows.scenarios import generator, paper_evaluation, save_npz, test_inputs


@dataclass(frozen=True)
class Params:
    #: finals on the target grid
    discrete: bool = False
    #: every timeslot's positions as genes (under the speed limit)
    per_timeslot: bool = False


def run(run, run_dir: str, log) -> dict:
    from uavswarm.problems import plots

    sp = run.scenario_params
    starts, jam = test_inputs(run)
    prob = EpochProblem(
        starts, jam, run.rule, run.radio, run.geometry, continuous_rule3=run.continuous_rule3, links=run.links
    )
    sol = progressing(
        prob,
        planner_of(run, run.algo, run.rule),
        generator=generator(run),
        discrete=sp.discrete,
        per_timeslot=sp.per_timeslot,
        dtype=run.dtype,
    )
    save_npz(
        os.path.join(run_dir, "progressing.npz"),
        trajectory=sol.trajectory.numpy(),
        jammer=jam.numpy(),
        fitness=sol.score.fitness.numpy(),
        feasible=sol.score.feasible.numpy(),
    )
    plots.ga_fitness(
        sol.ga.history,
        os.path.join(run_dir, "ga_fitness.png"),
        f"GA fitness evolution: progressing swarm, rule {run.rule}",
    )
    log(
        f"[{run.algo}] progressing swarm, rule {run.rule}: mean F {sol.score.fitness.double().mean():.3e}, "
        f"feasible {sol.score.feasible.double().mean() * 100:.1f} %"
    )
    return {"fitness_mean": float(sol.score.fitness.double().mean())}


evaluate = paper_evaluation
