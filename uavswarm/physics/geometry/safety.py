"""uavswarm.physics.geometry.safety: the closed loop's safety layer. Each step's displacements are
corrected so that no pair breaks the rule in force, inside the speed limit, and the swarm can
always reach the epoch's target cell.

The envelope (:func:`moving_cell`): at timeslot k of an epoch every UAV stays in the cell that moves
linearly from the start cell (k = 0) to the target cell (k = T - 1), shifted by the corridor per
epoch. It is exactly the set that every linearly blended epoch plan lives in (the planners' and the
epoch policies' plans), so the layer takes nothing from the closed loop that a plan made in advance
has; at the epoch's end it is the target cell, so the target is always reached.

The correction (:func:`safe_step`), per environment:

1. **Projection.** The wanted positions are pushed apart pair by pair (rule 2: at the new
   positions, by every timeslot so that the epoch's end can be met; rule 3: at each pair's
   continuous closest approach over the step), then pulled back into the moving cell and the
   speed limit, a few rounds (an iterative pairwise projection, as position-based dynamics does).
2. **A safe fallback.** The swarm translated as one into the next moving cell (the smallest such
   translation, at most the cell's per-step advance): every pair keeps its distance, continuously
   too, so it is safe whenever the swarm is now.
3. **Backtracking.** Each UAV keeps a share lambda of its projected move beyond the fallback;
   UAVs in a pair that still breaks the rule (with a small margin) halve their lambda, then drop to
   0, until no pair does. A pair with both UAVs at 0 holds its distance, so this ends within
   ``halvings + N`` rounds, and every step it returns keeps the rule by the project's own check.

Every candidate lies on the segment between the fallback and the projected positions, both inside
the moving cell and the speed limit, so every candidate is inside them too.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from uavswarm.physics.geometry.cells import GeometryConfig
from uavswarm.physics.geometry.collisions import check_collisions, check_rule, pair_index
from uavswarm.physics.geometry.repair import push_apart

__all__ = ["SAFETY_VERSION", "SafeStep", "moving_cell", "check_moving_cell", "safe_step"]

#: the version of :func:`safe_step`, bumped when its corrections change; a policy trained inside
#: the closed loop's safety layer is fingerprinted with it
SAFETY_VERSION = 1

#: the separation the layer keeps, relative to the rule's: float32 positions round by about
#: 1e-5 m, far below this (2 mm at 20 m)
SAFETY_MARGIN = 1e-4


def check_moving_cell(geometry: GeometryConfig) -> None:
    """Raise ``ValueError``, with the numbers, when the moving cell of :func:`moving_cell` cannot
    carry a swarm from one epoch into the next: the target cell must be the start cell moved by
    ``corridor_shift_m`` along x (then each epoch starts in the cell where the last one ended, and
    the cell advances ``corridor_shift_m / (T - 1)`` per timeslot, within the speed limit by
    :meth:`GeometryConfig.check_reachable`)."""
    g, s, t = geometry, geometry.start_cell, geometry.target_cell
    tol = 1e-6 * max(1.0, abs(g.corridor_shift_m), abs(t.x_max))
    moved = (s.x_min + g.corridor_shift_m, s.x_max + g.corridor_shift_m, s.y_min, s.y_max)
    if any(abs(a - b) > tol for a, b in zip(moved, (t.x_min, t.x_max, t.y_min, t.y_max))):
        raise ValueError(
            "the closed loop's safety layer needs the target cell to be the start cell moved by corridor_shift_m "
            f"along x: start {s} moved by {g.corridor_shift_m:g} m is [{moved[0]:g}, {moved[1]:g}] x "
            f"[{moved[2]:g}, {moved[3]:g}], but the target cell is {t}"
        )


def moving_cell(geometry: GeometryConfig, k: torch.Tensor, shift: torch.Tensor, dtype=torch.float32):
    """The moving cell at timeslot ``k`` [B] (0..T-1) of the epoch whose corridor is shifted by
    ``shift`` [B] m: (low, high) [B, D] (x, y, and in 3-D the altitude band)."""
    g, s, t = geometry, geometry.start_cell, geometry.target_cell
    f = k.to(dtype) / (g.timeslots - 1)
    shift = shift.to(dtype)

    def lerp(a: float, b: float):
        return a + (b - a) * f

    lo = [lerp(s.x_min, t.x_min) + shift, lerp(s.y_min, t.y_min)]
    hi = [lerp(s.x_max, t.x_max) + shift, lerp(s.y_max, t.y_max)]
    if g.altitude_m is not None:
        lo.append(torch.full_like(f, g.altitude_m[0]))
        hi.append(torch.full_like(f, g.altitude_m[1]))
    return torch.stack(lo, -1), torch.stack(hi, -1)


@dataclass
class SafeStep:
    """The corrected step: ``positions`` [E, N, D]; ``kept`` [E, N], the share of each UAV's projected
    move beyond the fallback that was kept (1: as projected); ``fallback`` [E, N, D], the safe
    translation."""

    positions: torch.Tensor
    kept: torch.Tensor
    fallback: torch.Tensor


def _into(old, base, cand, lo, hi, step):
    """Pull ``cand`` [E, N, D] back along the segment from ``base`` (inside the box [lo, hi] and within
    ``step`` of ``old``) until it is inside both: the exact largest share of the way."""
    d = cand - base
    lo, hi = lo.unsqueeze(1), hi.unsqueeze(1)
    # the box: per coordinate, base + mu d stays in [lo, hi]
    room = torch.where(
        d > 0, (hi - base) / d.clamp_min(1e-30), torch.where(d < 0, (lo - base) / d.clamp_max(-1e-30), 1.0)
    )
    mu = room.clamp(0.0, 1.0).amin(-1)
    # the ball: |base - old + mu d| <= step, base inside it (its largest root)
    w = base - old
    aa, bb, cc = (d * d).sum(-1), (w * d).sum(-1), (w * w).sum(-1) - step * step
    root = (-bb + torch.sqrt((bb * bb - aa * cc).clamp_min(0.0))) / aa.clamp_min(1e-30)
    mu = torch.where(aa > 1e-24, torch.minimum(mu, root.clamp(0.0, 1.0)), mu).unsqueeze(-1)
    return torch.where(mu == 1.0, cand, base + mu * d)  # (a step inside both: as it is, bit for bit)


def safe_step(
    old: torch.Tensor,
    wanted: torch.Tensor,
    rule: int,
    low: torch.Tensor,
    high: torch.Tensor,
    max_step: float,
    min_separation: float,
    *,
    continuous: bool = True,
    iterations: int = 6,
    halvings: int = 4,
    margin: float = SAFETY_MARGIN,
    project: bool = True,
) -> SafeStep:
    """Correct a step from ``old`` [E, N, D] (inside the moving cell of now, pairwise safe) toward
    ``wanted`` [E, N, D] so that the new positions lie in the next moving cell [``low``, ``high``]
    ([E, D]), within ``max_step`` of ``old``, and keep the rule (see the module docstring).
    ``project=False`` skips the projection (backtracking alone, to measure what it adds)."""
    rule = check_rule(rule)
    if old.shape != wanted.shape or old.dim() != 3:
        raise ValueError(
            f"safe_step: old and wanted must be [E, N, D] alike, got {tuple(old.shape)} and {tuple(wanted.shape)}"
        )
    for name, v in (("iterations", iterations), ("halvings", halvings)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise ValueError(f"safe_step: {name} must be an int >= 0, got {v!r}")
    step = max_step * (1.0 - 1e-6)  # inside the speed check's tolerance
    lo3, hi3 = low.unsqueeze(1), high.unsqueeze(1)
    # the fallback: the smallest translation of the whole swarm into the next moving cell
    need_lo, need_hi = lo3 - old.amin(1, keepdim=True), hi3 - old.amax(1, keepdim=True)
    v = torch.maximum(need_lo, need_hi.clamp_max(0.0))  # the value in [need_lo, need_hi] nearest 0
    fallback = old + v
    q = _into(old, fallback, wanted, low, high, step)
    e, n, d = old.shape
    if rule == 1:
        return SafeStep(q, torch.ones(e, n, dtype=old.dtype, device=old.device), fallback)
    sep = min_separation * (1.0 + margin)
    a, b = pair_index(n, old.device)
    if project and iterations:
        ang = torch.arange(a.numel(), dtype=old.dtype, device=old.device) * 2.399963  # golden angle
        split = torch.stack([torch.cos(ang), torch.sin(ang)], -1)
        box = ([low[:, c : c + 1] for c in range(d)], [high[:, c : c + 1] for c in range(d)])
        for _ in range(iterations):
            q = push_apart(q, a, b, sep, box, 1, split, starts=old if rule == 3 else None)
            q = _into(old, fallback, q, low, high, step)
    dq = q - fallback
    kept = torch.ones(e, n, dtype=old.dtype, device=old.device)
    for r in range(halvings + n + 1):
        cand = torch.where(kept.unsqueeze(-1) == 1.0, q, fallback + kept.unsqueeze(-1) * dq)
        traj = torch.stack([old, cand], 1)
        rows = check_collisions(traj, rule, sep, continuous=continuous, rtol=0.0, validate=False).pair_rows
        bad = (rows < sep) & ((kept[:, a] > 0) | (kept[:, b] > 0))
        if not bool(bad.any()):
            break
        hit = torch.zeros(e, n, dtype=old.dtype, device=old.device)
        hit.index_add_(1, a, bad.to(old.dtype)).index_add_(1, b, bad.to(old.dtype))
        kept = torch.where(hit > 0, kept * 0.5 if r < halvings else torch.zeros_like(kept), kept)
    return SafeStep(cand, kept, fallback)
