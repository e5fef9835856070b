"""uavswarm.physics.geometry.frame: rotating a scene about the swarm's centre of mass so the target
lies along +x, and back (the Adaptive Movement Model's frame)."""

from __future__ import annotations

from dataclasses import dataclass

import torch

# ----------------------------------------------------------------------------------------------
# rotation (Adaptive Movement Model)


def _align(t: torch.Tensor, points: torch.Tensor, batch_ndim: int) -> torch.Tensor:
    """View t [*batch, *rest] with singleton dims inserted so it broadcasts against points' event dims."""
    extra = points.dim() - 1 - batch_ndim
    if extra < 0:
        raise ValueError(f"points of shape {tuple(points.shape)} have fewer dims than the frame's batch {batch_ndim}")
    return t.reshape(*t.shape[:batch_ndim], *([1] * extra), *t.shape[batch_ndim:])


def rotate(points: torch.Tensor, angle_deg, center) -> torch.Tensor:
    """Rotate points [..., 2] counter-clockwise by angle_deg about center (both broadcast)."""
    points = torch.as_tensor(points)
    a = torch.deg2rad(torch.as_tensor(angle_deg, dtype=points.dtype, device=points.device))
    c = torch.as_tensor(center, dtype=points.dtype, device=points.device)
    cos, sin = torch.cos(a).unsqueeze(-1), torch.sin(a).unsqueeze(-1)
    rel = points - c
    rx, ry = rel[..., :1], rel[..., 1:]
    return c + torch.cat([cos * rx - sin * ry, sin * rx + cos * ry], dim=-1)


@dataclass
class AdaptiveFrame:
    """The corridor frame of the Adaptive Movement Model.

    ``center`` [..., 2] is the swarm's centre of mass at the start and ``angle_deg`` [...] the
    direction of the target seen from it. ``to_frame`` rotates by -angle about the centre (the
    target then lies along +x), ``from_frame`` rotates back. Points passed to either have the
    frame's batch dims first, then any event dims, then xy (e.g. [..., N, 2] or [..., T, N, 2]).
    """

    center: torch.Tensor
    angle_deg: torch.Tensor

    @classmethod
    def from_target(cls, starts: torch.Tensor, target: torch.Tensor) -> AdaptiveFrame:
        """starts [..., N, 2], target [..., 2]."""
        starts = torch.as_tensor(starts)
        if starts.dim() < 2 or starts.shape[-1] != 2:
            raise ValueError(f"starts must have shape [..., N, 2], got {tuple(starts.shape)}")
        target = torch.as_tensor(target, dtype=starts.dtype, device=starts.device)
        center = starts.mean(dim=-2)
        center, target = torch.broadcast_tensors(center, target)
        d = target - center
        if bool((torch.linalg.vector_norm(d, dim=-1) == 0).any()):
            raise ValueError("target coincides with the swarm's centre of mass: the direction is undefined")
        angle = torch.rad2deg(torch.atan2(d[..., 1], d[..., 0]))
        return cls(center=center, angle_deg=angle)

    def to_frame(self, points: torch.Tensor) -> torch.Tensor:
        nb = self.angle_deg.dim()
        return rotate(points, _align(-self.angle_deg, points, nb), _align(self.center, points, nb))

    def from_frame(self, points: torch.Tensor) -> torch.Tensor:
        nb = self.angle_deg.dim()
        return rotate(points, _align(self.angle_deg, points, nb), _align(self.center, points, nb))
