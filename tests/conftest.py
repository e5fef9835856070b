import os
import sys

import pytest
import torch

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:  # tests also use benchmarks/reference.py, the per-sample oracle
    sys.path.insert(0, ROOT)

os.environ.setdefault("WANDB_MODE", "disabled")

DEVICES = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])


@pytest.fixture(params=DEVICES)
def device(request):
    return torch.device(request.param)
