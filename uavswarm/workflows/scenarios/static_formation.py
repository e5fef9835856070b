"""scenario=static_formation: positions (and nulls) in a fixed cell."""

from __future__ import annotations

import os
from dataclasses import dataclass

import torch

from uavswarm.planners.scenarios import static_formation
from uavswarm.workflows.artifacts import planner_of
from uavswarm.workflows.scenarios import generator, paper_evaluation, save_npz


@dataclass(frozen=True)
class Params:
    #: false: positions only, nulls at the jammer
    optimise_nulls: bool = True
    jammers: tuple = ((0.0, 500.0), (60.0, 500.0), (120.0, 500.0))


def run(run, run_dir: str, log) -> dict:
    from uavswarm.problems import plots

    sp = run.scenario_params
    jam = torch.tensor(sp.jammers, dtype=run.dtype)
    sol = static_formation(
        jam,
        run.geometry.start_cell,
        run.radio,
        planner_of(run, run.algo, run.rule),
        generator=generator(run),
        rule=run.rule,
        optimise_nulls=sp.optimise_nulls,
        links=run.links,
        dtype=run.dtype,
    )
    save_npz(
        os.path.join(run_dir, "static_formation.npz"),
        positions=sol.positions.numpy(),
        nulls=sol.nulls.numpy(),
        fitness=sol.fitness.numpy(),
        jammer=jam.numpy(),
    )
    plots.ga_fitness(sol.ga.history, os.path.join(run_dir, "ga_fitness.png"), "GA fitness evolution: static formation")
    log(f"[{run.algo}] static formation, rule {run.rule}: mean F {float(sol.fitness.double().mean()):.3e}")
    return {"fitness_mean": float(sol.fitness.double().mean())}


evaluate = paper_evaluation
