"""One module per scenario of the paper: ``Params`` (mirrored by ``conf/scenario/<name>.yaml``)
and ``run(run, run_dir, log) -> dict``, run by ``python train.py algo=ga scenario=<name>``."""

from __future__ import annotations

import numpy as np
import torch

from ..._io import atomic_write


def save_npz(path: str, **arrays) -> str:
    return atomic_write(path, lambda f: np.savez(f, **{k: np.asarray(v) for k, v in arrays.items()}), suffix=".npz")


def generator(run) -> torch.Generator:
    return torch.Generator().manual_seed(run.seed)


def test_inputs(run):
    from ...datasets import default_test_inputs_path
    from ...scenarios import load_paper_test_inputs

    starts, jam = load_paper_test_inputs(run.eval.test_inputs or default_test_inputs_path(), dtype=run.dtype)
    return starts, jam
