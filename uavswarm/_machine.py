"""uavswarm._machine: the machine a wall time was measured on.

A planner's time per run holds only on the machine that measured it: data sets keep the
description beside their time, and a time kept from another machine is measured again before a
table reports it (:func:`uavswarm.learning.datasets.seconds_per_run`). The docs' stamps use the same
words."""

from __future__ import annotations

import os
import platform

__all__ = ["describe"]


def describe() -> str:
    """The CPU's model name, the cores, the GPU (or "no GPU"), Python's and torch's versions."""
    import torch

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name"))
    except (OSError, StopIteration):
        pass
    gpu = torch.cuda.get_device_name(0) if torch.cuda.is_available() else "no GPU"
    return f"{cpu}, {os.cpu_count()} cores, {gpu}, Python {platform.python_version()}, torch {torch.__version__}"
