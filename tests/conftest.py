import os
import sys

import pytest
import torch

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:  # tests also use benchmarks/reference.py, the per-sample oracle
    sys.path.insert(0, ROOT)

os.environ.setdefault("WANDB_MODE", "disabled")
#: the environment of the entry points run as subprocesses (the checkout first on the path)
ENV = {**os.environ, "WANDB_MODE": "disabled", "PYTHONPATH": ROOT}


def run_cli(*args, timeout=600):
    """``python <args>`` in the checkout (train.py, evaluate.py), output captured."""
    import subprocess

    return subprocess.run([sys.executable, *args], cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=timeout)


def sweep_summaries(sweep_dir) -> list[dict]:
    """The ``summary.json`` of every job of a Hydra sweep under ``sweep_dir``."""
    import json

    return [
        json.load(open(os.path.join(root, "summary.json")))
        for root, _, files in os.walk(sweep_dir)
        if "summary.json" in files
    ]


DEVICES = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])


@pytest.fixture(params=DEVICES)
def device(request):
    return torch.device(request.param)
