"""uavswarm.physics.geometry.motion: timeslots and the speed limit: the linear blend of an epoch
(:func:`interpolate`), step lengths, the reach of one epoch (:func:`within_reach`) and the
formation-keeping plan."""

from __future__ import annotations

import torch

from uavswarm.physics.geometry.cells import Cell

# ----------------------------------------------------------------------------------------------
# timeslots and the speed limit


def interpolate(start: torch.Tensor, final: torch.Tensor, timeslots: int = 6) -> torch.Tensor:
    """Linear blend p_t = p_0 + (t / (T-1)) (p_final - p_0), t = 0..T-1: [..., N, 2] -> [..., T, N, 2]."""
    if start.shape[-1] not in (2, 3) or final.shape[-1] != start.shape[-1]:
        raise ValueError(
            f"start and final must have shape [..., N, 2] (or [..., N, 3] in 3-D), got "
            f"{tuple(start.shape)}, {tuple(final.shape)}"
        )
    if not (isinstance(timeslots, int) and timeslots >= 2):
        raise ValueError(f"timeslots must be an int >= 2, got {timeslots!r}")
    dtype = torch.promote_types(start.dtype, final.dtype)
    if not dtype.is_floating_point:
        dtype = torch.float32
    s = torch.linspace(0.0, 1.0, timeslots, dtype=dtype, device=start.device).view(timeslots, 1, 1)
    start, final = start.to(dtype).unsqueeze(-3), final.to(dtype).unsqueeze(-3)
    # not addcmul: its fused multiply-add rounds differently, and plans whose UAVs meet at one
    # timeslot (d -> d0, bearing undefined) would score differently from earlier releases
    return start + s * (final - start)


def step_lengths(trajectory: torch.Tensor) -> torch.Tensor:
    """Distance each UAV moves in each timeslot: [..., T, N, 2] -> [..., T-1, N]."""
    return torch.linalg.vector_norm(trajectory[..., 1:, :, :] - trajectory[..., :-1, :, :], dim=-1)


#: relative tolerance of the speed check: a step longer than max_step_m * (1 + SPEED_RTOL)
#: breaks the limit (the rounding of a step pulled to exactly the limit does not)
SPEED_RTOL = 1e-6
#: how far (m) past the target cell's edge a final may lie and still count as in it (the rounding
#: of a final pulled onto the cell's edge does not break it)
CELL_TOL_M = 1e-4


def within_reach(
    start: torch.Tensor, final: torch.Tensor, max_displacement_m: float, low=None, high=None, rounds: int = 8
) -> torch.Tensor:
    """Finals [..., N, D] a linear blend from ``start`` (broadcasting) can reach under the speed
    limit: a final farther than ``max_displacement_m`` from its start is moved into the disc of
    that radius about the start and, with ``low``/``high`` (the target cell's bounds, [D]
    tensors or sequences), into the cell too (alternating projections onto the two convex sets,
    the cell first, ending on the disc). Where the two sets meet in a thin lens (a start at
    nearly the reach from the cell) the projections converge slowly; a final they leave more than
    ``CELL_TOL_M`` outside the cell is moved back along the segment to the cell's point nearest its
    start (in both sets wherever the cell can be reached, so the segment is) to where it enters
    the cell. Every other final is returned bit for bit."""
    disp = final - start
    length = torch.linalg.vector_norm(disp, dim=-1, keepdim=True)
    far = length > max_displacement_m
    if not bool(far.any()):
        return final

    def pull(p):
        d = p - start
        n = torch.linalg.vector_norm(d, dim=-1, keepdim=True)
        return torch.where(n > max_displacement_m, start + d * (max_displacement_m / n.clamp_min(1e-30)), p)

    p = final
    if low is None:
        p = pull(p)
    else:
        lo = torch.as_tensor(low, dtype=final.dtype, device=final.device)
        hi = torch.as_tensor(high, dtype=final.dtype, device=final.device)
        for _ in range(rounds):
            p = pull(torch.maximum(torch.minimum(p, hi), lo))
        out = far & ((p < lo - CELL_TOL_M) | (p > hi + CELL_TOL_M)).any(-1, keepdim=True)
        if bool(out.any()):
            q = torch.maximum(torch.minimum(start, hi), lo).expand_as(p)  # the cell's point nearest the start
            d = p - q
            inf = torch.full_like(d, float("inf"))
            # the largest t in [0, 1] with q + t d in the cell, coordinate by coordinate
            t = torch.where(d > 0, (hi - q) / d, torch.where(d < 0, (lo - q) / d, inf)).amin(-1, keepdim=True)
            p = torch.where(out, torch.maximum(torch.minimum(q + t.clamp(0.0, 1.0) * d, hi), lo), p)
    return torch.where(far, p, final)


def speed_violations(trajectory: torch.Tensor, max_step_m: float) -> torch.Tensor:
    """bool [...] of trajectories [..., T, N, D]: some UAV moves more than ``max_step_m`` in one
    timeslot (beyond the relative tolerance ``SPEED_RTOL``)."""
    return (step_lengths(trajectory) > max_step_m * (1.0 + SPEED_RTOL)).flatten(-2).any(dim=-1)


def speed_excess(trajectory: torch.Tensor, max_step_m: float) -> torch.Tensor:
    """Metres [...] of trajectories [..., T, N, D]: the summed excess of every step over ``max_step_m``."""
    return (step_lengths(trajectory) - max_step_m).clamp_min(0.0).flatten(-2).sum(dim=-1)


def keep_formation(starts: torch.Tensor, cell: Cell, shift_m: float, altitude_m=None) -> torch.Tensor:
    """The formation-keeping plan: the starts translated by ``shift_m`` along +x, clipped into
    ``cell`` (with the released cells no clipping happens, and every start distance is kept).
    In 3-D (starts [..., N, 3]) the altitudes stay, clipped into ``altitude_m`` when given."""
    if starts.shape[-1] == 3:
        xy = cell.clip(starts[..., :2] + torch.tensor([shift_m, 0.0], dtype=starts.dtype, device=starts.device))
        z = starts[..., 2:] if altitude_m is None else starts[..., 2:].clamp(*altitude_m)
        return torch.cat([xy, z], -1)
    return cell.clip(starts + torch.tensor([shift_m, 0.0], dtype=starts.dtype, device=starts.device))


def limit_steps(trajectory: torch.Tensor, max_step_m: float) -> torch.Tensor:
    """Clip every step of a trajectory [..., T, N, 2] to at most ``max_step_m``, in order.

    Timeslot t is moved toward t-1 (already clipped) along the planned step, so the result
    respects the speed limit and keeps each planned direction of travel; t = 0 is kept.
    """
    out = [trajectory[..., 0, :, :]]
    for t in range(1, trajectory.shape[-3]):
        step = trajectory[..., t, :, :] - out[-1]
        length = torch.linalg.vector_norm(step, dim=-1, keepdim=True)
        scale = torch.clamp_max(max_step_m / length.clamp_min(1e-30), 1.0)
        out.append(out[-1] + step * scale)
    return torch.stack(out, dim=-3)
