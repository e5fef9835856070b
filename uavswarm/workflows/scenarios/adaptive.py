"""scenario=adaptive: the Adaptive Movement Model, a mission toward a target in any direction."""

from __future__ import annotations

import os
from dataclasses import dataclass

import torch

from uavswarm._checks import require_ints
from uavswarm.planners.scenarios import adaptive
from uavswarm.problems.inputs import sample_disc
from uavswarm.workflows.artifacts import planner_of
from uavswarm.workflows.scenarios import generator, paper_evaluation, save_npz


@dataclass(frozen=True)
class Params:
    #: any direction: the scene is solved in the rotated corridor frame
    target: tuple = (-250.0, 300.0)
    jammer: tuple = (0.0, 500.0)
    max_epochs: int = 20
    #: how many swarms (starts drawn in the disc of radius 30 m about (30, 30))
    swarms: int = 4

    def __post_init__(self) -> None:
        require_ints(self, ("max_epochs", "swarms"))
        for key in ("target", "jammer"):
            if len(getattr(self, key)) != 2:
                raise ValueError(f"{key} must be [x, y], got {getattr(self, key)!r}")


def run(run, run_dir: str, log) -> dict:
    from uavswarm.problems import plots

    sp = run.scenario_params
    g = generator(run)
    starts = sample_disc(sp.swarms, generator=g, dtype=run.dtype)
    tgt = torch.tensor(sp.target, dtype=run.dtype).expand(sp.swarms, 2)
    jam = torch.tensor(sp.jammer, dtype=run.dtype).expand(sp.swarms, 2)
    m = adaptive(
        starts,
        jam,
        tgt,
        run.rule,
        run.radio,
        run.geometry,
        planner_of(run, run.algo, run.rule),
        generator=g,
        max_epochs=sp.max_epochs,
        dtype=run.dtype,
        continuous_rule3=run.continuous_rule3,
        links=run.links,
    )
    save_npz(
        os.path.join(run_dir, "adaptive.npz"),
        trajectory=m.trajectory.numpy(),
        angle_deg=m.angle_deg.numpy(),
        epochs=m.epochs.numpy(),
    )
    plots.mission_path(
        m.trajectory[0].numpy(),
        int(m.epochs[0]),
        os.path.join(run_dir, "adaptive.png"),
        jam[0].numpy(),
        tgt[0].numpy(),
        f"Adaptive Movement Model: rotation {float(m.angle_deg[0]):.1f} deg",
    )
    return {"angle_deg": m.angle_deg.tolist(), "epochs": m.epochs.tolist()}


evaluate = paper_evaluation
