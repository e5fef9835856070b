"""uavswarm.physics.radio.inputs: the kernel's input checks and its batch-last layout.

Positions, nulls and jammers are checked (shapes, finite values, the coordinates' resolution) and
flattened to batch-last rows; a bad input raises ``ValueError`` naming it.
"""

from __future__ import annotations

import math

import torch

# ----------------------------------------------------------------------------------------------
# input checks


def as_float(x, name: str, dtype, device) -> torch.Tensor:
    if not isinstance(x, torch.Tensor):
        try:
            x = torch.as_tensor(x)
        except Exception as exc:  # noqa: BLE001 - re-raised with the argument's name
            raise TypeError(f"{name} must be a tensor or array of numbers, got {type(x).__name__}") from exc
    if not (x.is_floating_point() or x.dtype in (torch.int8, torch.int16, torch.int32, torch.int64, torch.uint8)):
        raise TypeError(f"{name} must hold real numbers, got dtype {x.dtype}")
    return x.to(dtype=dtype, device=device)


def check_finite(x: torch.Tensor, name: str) -> None:
    bad = ~torch.isfinite(x)
    if bool(bad.any()):
        idx = tuple(int(i) for i in bad.nonzero()[0])
        raise ValueError(f"{name} contains NaN or infinite values (first at index {idx}: {x[idx].item()})")


#: the coarsest rounding of a UAV coordinate the model accepts (metres): float32 resolves it up
#: to |x| ~ 84 km, float64 far beyond; a scene further out must be float64 or re-centred
COORDINATE_RESOLUTION_M = 1e-2


def check_coordinates(x: torch.Tensor, name: str) -> None:
    """Raise ValueError (naming ``name``) for NaN / infinite coordinates, or for coordinates so
    large that their dtype rounds them coarser than :data:`COORDINATE_RESOLUTION_M`."""
    check_finite(x, name)
    if x.numel() and x.is_floating_point():
        big = float(x.detach().abs().amax())
        ulp = big * torch.finfo(x.dtype).eps
        if ulp > COORDINATE_RESOLUTION_M:
            raise ValueError(
                f"{name} reach |{big:.4g}| m, where {x.dtype} rounds to {ulp:.3g} m (the model needs "
                f"{COORDINATE_RESOLUTION_M} m): pass float64 or coordinates relative to the scene "
                "(e.g. minus its centroid)"
            )


def result_dtype(dtype, *xs) -> torch.dtype:
    if dtype is not None:
        if dtype not in (torch.float32, torch.float64):
            raise ValueError(f"dtype must be torch.float32 or torch.float64, got {dtype}")
        return dtype
    floats = [x.dtype for x in xs if isinstance(x, torch.Tensor) and x.is_floating_point()]
    if torch.float64 in floats:
        return torch.float64
    return torch.float32


def device_of(*xs) -> torch.device:
    for x in xs:
        if isinstance(x, torch.Tensor):
            return x.device
    return torch.device("cpu")


def prepare_inputs(positions, nulls_deg, jammer, multi_jammer: bool, dtype, validate: bool):
    dtype = result_dtype(dtype, positions, nulls_deg, jammer)
    device = device_of(positions, nulls_deg, jammer)
    pos = as_float(positions, "positions", dtype, device)
    at_jammer = nulls_deg is None
    nul = pos[..., 0] if at_jammer else as_float(nulls_deg, "nulls_deg", dtype, device)
    jam = as_float(jammer, "jammer", dtype, device)
    if pos.dim() < 2 or pos.shape[-1] not in (2, 3):
        raise ValueError(f"positions must have shape [..., N, 2] (metres; [..., N, 3] in 3-D), got {tuple(pos.shape)}")
    dims = pos.shape[-1]
    n = pos.shape[-2]
    if n < 2:
        raise ValueError(f"positions must hold at least 2 UAVs (shape [..., N, 2]), got N = {n}")
    if nul.dim() < 1 or nul.shape[-1] != n:
        raise ValueError(f"nulls_deg must have shape [..., N] with N = {n} (from positions), got {tuple(nul.shape)}")
    if multi_jammer:
        if jam.dim() < 2 or jam.shape[-1] != dims:
            raise ValueError(
                f"with multi_jammer=True, jammer must have shape [..., J, {dims}] (as the positions), "
                f"got {tuple(jam.shape)}"
            )
    else:
        if jam.dim() < 1 or jam.shape[-1] != dims:
            raise ValueError(
                f"jammer must have shape [..., {dims}] (as the positions; pass multi_jammer=True for "
                f"[..., J, {dims}]), got {tuple(jam.shape)}"
            )
        jam = jam.unsqueeze(-2)
    try:
        batch = torch.broadcast_shapes(pos.shape[:-2], nul.shape[:-1], jam.shape[:-2])
    except RuntimeError:
        raise ValueError(
            "the leading (batch) dimensions do not broadcast: positions "
            f"{tuple(pos.shape[:-2])}, nulls_deg {tuple(nul.shape[:-1])}, jammer {tuple(jam.shape[:-2])}"
        ) from None
    if validate:
        check_coordinates(pos, "positions")
        if not at_jammer:
            check_finite(nul, "nulls_deg")
        check_finite(jam, "jammer")
    return pos, (None if at_jammer else nul), jam, batch, dtype, device


def batch_last(x: torch.Tensor, batch: torch.Size, tail: tuple[int, ...]) -> torch.Tensor:
    """[..., *tail] broadcast to batch -> contiguous [*tail, B], in one strided copy from any layout."""
    b = math.prod(batch)
    nb, nt = len(batch), len(tail)
    out = torch.empty(*tail, *batch, dtype=x.dtype, device=x.device)
    out.copy_(x.expand(*batch, *tail).permute(*range(nb, nb + nt), *range(nb)))
    return out.view(*tail, b)
