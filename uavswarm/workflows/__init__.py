"""uavswarm.workflows: what ``train.py`` and ``evaluate.py`` do, without Hydra.

Both take a :class:`uavswarm.workflows.config.RunConfig`. ``train`` runs the configured algorithm's
``train`` (its module in ``workflows/algorithms/``, found through :mod:`uavswarm.workflows.registry`);
``evaluate`` asks every algorithm of ``eval.algorithms`` for its rows of the comparison table
(``workflows/evaluation.py``). Artefacts are found, named and checked by ``workflows/artifacts.py``.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable

from uavswarm import threads
from uavswarm._io import atomic_json, check_writable
from uavswarm.physics import radio
from uavswarm.workflows import registry
from uavswarm.workflows.config import RunConfig, check_output_dirs

__all__ = ["train", "evaluate", "prepare"]


def prepare(run: RunConfig) -> int:
    """Apply the run's process-wide settings: the thread policy and the compiled kernel."""
    radio.set_compile(run.compile)
    return threads.set_threads(run.threads, jobs=run.launcher_jobs, cap=run.launcher_cap)


def train(run: RunConfig, run_dir: str, log: Callable = print) -> dict:
    """Train / run the configured algorithm; returns a summary (also written to run_dir/summary.json)."""
    check_output_dirs(run, "train")
    check_writable(run_dir, "the run directory")
    t0 = time.perf_counter()
    n_threads = prepare(run)
    out = registry.algorithm(run.algo).function("train")(run, run_dir, log)
    out = {"algo": run.algo, "rule": run.rule, "seconds": time.perf_counter() - t0, "threads": n_threads, **out}
    atomic_json(os.path.join(run_dir, "summary.json"), out)
    return out


def evaluate(run: RunConfig, log: Callable = print) -> dict:
    """The configured scenario's evaluation: the paper's comparison table for the paper's
    scenarios, the world's table for a world beyond it (``scenario=world`` and its presets)."""
    check_output_dirs(run, "evaluate")
    prepare(run)
    return registry.scenario(run.scenario).function("evaluate")(run, log)
