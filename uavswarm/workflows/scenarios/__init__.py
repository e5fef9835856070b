"""One module per scenario: ``Params`` (what ``scenario=<name>`` composes),
``run(run, run_dir, log) -> dict``, run by ``python train.py algo=ga scenario=<name>``, and
``evaluate(run, log) -> dict``, run by ``python evaluate.py scenario=<name>``: for the paper's
five scenarios the paper's comparison table (:func:`paper_evaluation`), for ``world`` its own."""

from __future__ import annotations

import numpy as np
import torch

from uavswarm._io import atomic_write


def paper_evaluation(run, log) -> dict:
    """The paper's comparison (``workflows/evaluation.py``): every algorithm on the authors' test set."""
    from uavswarm.workflows.evaluation import evaluate

    return evaluate(run, log)


def save_npz(path: str, **arrays) -> str:
    return atomic_write(path, lambda f: np.savez(f, **{k: np.asarray(v) for k, v in arrays.items()}), suffix=".npz")


def generator(run) -> torch.Generator:
    return torch.Generator().manual_seed(run.seed)


def test_inputs(run):
    from uavswarm.problems.inputs import default_test_inputs_path, load_paper_test_inputs

    starts, jam = load_paper_test_inputs(
        run.eval.test_inputs or default_test_inputs_path(), dtype=run.dtype, geometry=run.geometry
    )
    return starts, jam
