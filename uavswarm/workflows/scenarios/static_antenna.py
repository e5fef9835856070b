"""scenario=static_antenna: nulls only, the UAVs fixed in the four formations."""

from __future__ import annotations

import os
from dataclasses import dataclass

import torch

from uavswarm.physics.radio import link_metrics
from uavswarm.planners.scenarios import static_antenna
from uavswarm.problems.inputs import FORMATIONS
from uavswarm.workflows.artifacts import planner_of
from uavswarm.workflows.scenarios import generator, paper_evaluation, save_npz


@dataclass(frozen=True)
class Params:
    #: jammer positions (m); every formation of uavswarm.problems.inputs.FORMATIONS faces each
    jammers: tuple = ((30.0, 500.0), (90.0, 500.0), (0.0, 30.0), (1000.0, 30.0))


def run(run, run_dir: str, log) -> dict:
    from uavswarm.problems import plots

    jammers = run.scenario_params.jammers
    pos = torch.tensor(list(FORMATIONS.values()), dtype=run.dtype).repeat(len(jammers), 1, 1)
    jam = torch.tensor(jammers, dtype=run.dtype).repeat_interleave(len(FORMATIONS), 0)
    sol = static_antenna(
        pos,
        jam,
        run.radio,
        planner_of(run, run.algo, run.rule),
        generator=generator(run),
        links=run.links,
        dtype=run.dtype,
    )
    base = link_metrics(pos, "jammer", jam, run.radio, run.links).fitness
    gain = (sol.fitness / base - 1) * 100
    log(f"[{run.algo}] static antenna: the planner vs nulls at the jammer: +{gain.min():.0f} % to +{gain.max():.0f} %")
    save_npz(
        os.path.join(run_dir, "static_antenna.npz"),
        positions=pos.numpy(),
        jammer=jam.numpy(),
        nulls=sol.nulls.numpy(),
        fitness=sol.fitness.numpy(),
        baseline=base.numpy(),
    )
    plots.ga_fitness(sol.ga.history, os.path.join(run_dir, "ga_fitness.png"), "GA fitness evolution: static antenna")
    return {"gain_pct_min": float(gain.min()), "gain_pct_max": float(gain.max())}


evaluate = paper_evaluation
