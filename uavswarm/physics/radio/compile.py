"""uavswarm.physics.radio.compile: the kernel through ``torch.compile`` (optional)."""

from __future__ import annotations

import os

import torch

from uavswarm.physics.radio import kernels
from uavswarm.physics.radio.kernels import kernel_dense, kernel_unrolled

# ----------------------------------------------------------------------------------------------
# optional torch.compile of the kernel

COMPILE = {"enabled": os.environ.get("UAVSWARM_COMPILE", "0") == "1", "fn": None, "dense": None}


def set_compile(enabled: bool = True) -> None:
    """Run the kernel through ``torch.compile`` (inductor): about 3x the eager throughput on
    CPU, after a compilation of roughly 20 s per configuration and chunk width (widths are
    padded to powers of two from 1,024 up, so a process compiles a handful of graphs). Needs a
    C++ compiler at run time (CPU) or Triton (CUDA). Also enabled by ``UAVSWARM_COMPILE=1``.
    Results agree with the eager kernel to float rounding (about 1e-5 relative in float32)."""
    COMPILE["enabled"] = bool(enabled)


def compile_enabled() -> bool:
    return COMPILE["enabled"]


def raise_recompile_limit() -> None:
    # one graph per (chunk width, keep_links, nulls given or at the jammer, config): more than
    # dynamo's default of 8 recompilations, after which it would silently fall back to eager
    import torch._dynamo as dynamo

    for key in ("recompile_limit", "cache_size_limit"):  # the name changed across torch versions
        if hasattr(dynamo.config, key):
            setattr(dynamo.config, key, max(getattr(dynamo.config, key), 64))


def compiled_kernel(n: int = 4):
    """The kernel for n UAVs through torch.compile (one compiled function per path)."""
    key = "dense" if n >= kernels.DENSE_FROM_N else "fn"
    if COMPILE[key] is None:
        raise_recompile_limit()
        COMPILE[key] = torch.compile(kernel_dense if key == "dense" else kernel_unrolled, dynamic=False)
    return COMPILE[key]


def padded_width(width: int, chunk: int) -> int:
    w = 1024
    while w < width:
        w *= 2
    return min(max(w, width), max(chunk, width))
