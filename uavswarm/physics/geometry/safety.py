"""uavswarm.physics.geometry.safety: the closed loop's safety layer. Each step's displacements are
corrected so that no pair breaks the rule in force, inside the speed limit, and the swarm can
always reach the epoch's target cell.

Two envelopes keep the target reachable, one per kind of rule:

- **Rule 3** (no pair closer than 20 m at any time, continuously): the *moving cell*
  (:func:`moving_cell`). At timeslot k of an epoch every UAV stays in the cell that moves linearly
  from the start cell (k = 0) to the target cell (k = T - 1), shifted by the corridor per epoch:
  exactly the set every linearly blended epoch plan lives in, so the layer takes nothing from the
  closed loop that a plan made in advance has. The fallback is the swarm translated as one into
  the next moving cell (at most the cell's per-step advance): every pair keeps its distance,
  continuously too, so it is safe whenever the swarm is now.
- **Rules 1-2** (rule 2: 20 m at the epoch's end only): the *reach balls*. Each UAV has a reference
  final, the epoch's start formation moved into the target cell by the corridor shift (separated
  and inside the cell, as the starts are); after a step with r >= 1 steps left it stays within
  r x ``max_step`` of it, inside the corridor, and after the last one anywhere in the target
  cell. The fallback is a step straight toward the reference final, so at the epoch's end the
  reference formation is always there to fall back on; mid-epoch the UAVs may pass as close as
  they like, as rule 2 allows.

The correction (:func:`safe_step`), per environment:

1. **Into the envelope.** The wanted positions are pulled back exactly into the box, the speed
   limit and (rules 1-2) the reach ball, along the segment from the fallback.
2. **Projection.** They are then pushed apart pair by pair (rule 2: at the epoch's end; rule 3:
   at each pair's continuous closest approach over the step) and pulled back again, up to
   ``iterations`` rounds: an iterative pairwise projection, as position-based dynamics or a
   relaxed CBF projection does. It pushes pairs to ``PROJECTION_MARGIN`` (2 cm at 20 m) beyond
   the separation the backtracking checks: pushed to that separation itself, float32 rounding
   leaves about half of the pushed pairs a few um short, and each of those would be backtracked.
3. **Backtracking.** Each UAV keeps a share lambda of its move beyond the fallback; UAVs
   in a pair that still breaks the rule (with a small margin) halve their lambda, then drop to 0,
   until no pair does. A pair with both UAVs at 0 is safe (rule 3: it holds its distance; rule 2:
   the reference formation is separated), so this ends within ``halvings + N`` rounds, and every
   step it returns keeps the rule by the project's own check.

Why the projection comes first (``benchmarks/safety.py``): a policy that imitates a planner aims
at formations whose nearest pairs sit on the 20 m boundary, and any imprecision puts them a little
inside it. The backtracking alone then takes back half a move or more of every UAV in such a pair
and the formation drifts from the plan, step after step; the projection moves them apart by the
shortfall. On random and adversarial actions, which break the rule by metres, the two keep about
as much of the wanted step. ``project=False`` is the backtracking alone.

Every candidate lies on the segment between the fallback and the projected positions, both inside
the box, the speed limit and the reach ball, so every candidate is inside them too.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from uavswarm.physics.geometry.cells import GeometryConfig
from uavswarm.physics.geometry.collisions import check_collisions, check_rule, pair_index
from uavswarm.physics.geometry.repair import push_apart

__all__ = [
    "SAFETY_VERSION",
    "SafeStep",
    "moving_cell",
    "check_moving_cell",
    "reference_finals",
    "step_envelope",
    "safe_step",
]

#: the version of :func:`safe_step`, bumped when its corrections change; a policy trained inside
#: the closed loop's safety layer is fingerprinted with it
SAFETY_VERSION = 3

#: the separation the layer keeps, relative to the rule's: float32 positions round by about
#: 1e-5 m, far below this (2 mm at 20 m)
SAFETY_MARGIN = 1e-4

#: how much farther than the checked separation the projection pushes pairs, relative to the
#: rule's (see the module docstring)
PROJECTION_MARGIN = 1e-3


def check_moving_cell(geometry: GeometryConfig) -> None:
    """Raise ``ValueError``, with the numbers, when the layer's envelopes cannot carry a swarm from
    one epoch into the next (the moving cell and the reference finals are the start cell moved):
    the target cell must be the start cell moved by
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


def reference_finals(geometry: GeometryConfig, starts: torch.Tensor) -> torch.Tensor:
    """The epoch's reference finals of rules 1-2 [E, N, D]: its start formation ``starts`` moved by
    the corridor shift along x, into the target cell."""
    shift = torch.zeros(starts.shape[-1], dtype=starts.dtype, device=starts.device)
    shift[0] = geometry.corridor_shift_m
    return starts + shift


def step_envelope(
    geometry: GeometryConfig, rule: int, reached: torch.Tensor, shift: torch.Tensor, starts: torch.Tensor
):
    """What :func:`safe_step` keeps a closed-loop step in, the step reaching timeslot ``reached``
    [E] (1..T-1) of the epoch whose corridor is shifted by ``shift`` [E] m and whose swarm started
    at ``starts`` [E, N, D]: (low, high, reference, remaining). Rule 3: the moving cell, no
    reference. Rules 1-2: the corridor (at the epoch's end, the target cell), the reference finals
    and the steps left after this one."""
    if rule == 3:
        return *moving_cell(geometry, reached, shift), None, None
    g, last = geometry, torch.full_like(reached, geometry.timeslots - 1)
    start_low, _ = moving_cell(g, torch.zeros_like(reached), shift, starts.dtype)
    target_low, target_high = moving_cell(g, last, shift, starts.dtype)
    remaining = last - reached
    low = torch.where((remaining == 0).unsqueeze(-1), target_low, start_low)  # the corridor, or the target cell
    return low, target_high, reference_finals(g, starts), remaining


@dataclass
class SafeStep:
    """The corrected step: ``positions`` [E, N, D]; ``kept`` [E, N], the share of each UAV's projected
    move beyond the fallback that was kept (1: as projected); ``fallback`` [E, N, D], the safe
    translation."""

    positions: torch.Tensor
    kept: torch.Tensor
    fallback: torch.Tensor


def _ball_share(base, d, center, radius):
    """The largest mu in [0, 1] with |base + mu d - center| <= radius (base inside the ball) [E, N]."""
    w = base - center
    aa, bb, cc = (d * d).sum(-1), (w * d).sum(-1), (w * w).sum(-1) - radius * radius
    root = (-bb + torch.sqrt((bb * bb - aa * cc).clamp_min(0.0))) / aa.clamp_min(1e-30)
    return torch.where(aa > 1e-24, root.clamp(0.0, 1.0), torch.ones_like(aa))


def _pick(t, idx):
    """The rows ``idx`` of ``t`` (all of them for None; None stays None): the environments a round
    of :func:`safe_step` still works on."""
    return t if idx is None or t is None else t[idx]


def _into(old, base, cand, lo, hi, step, reach=None):
    """Pull ``cand`` [E, N, D] back along the segment from ``base`` (inside the box [lo, hi], within
    ``step`` of ``old`` and, with ``reach`` = (centers [E, N, D], radii [E, 1]), inside those balls)
    until it is inside them all: the exact largest share of the way."""
    d = cand - base
    lo, hi = lo.unsqueeze(1), hi.unsqueeze(1)
    # the box: per coordinate, base + mu d stays in [lo, hi]
    room = torch.where(
        d > 0, (hi - base) / d.clamp_min(1e-30), torch.where(d < 0, (lo - base) / d.clamp_max(-1e-30), 1.0)
    )
    mu = torch.minimum(room.clamp(0.0, 1.0).amin(-1), _ball_share(base, d, old, step))
    if reach is not None:
        mu = torch.minimum(mu, _ball_share(base, d, reach[0], reach[1]))
    mu = mu.unsqueeze(-1)
    return torch.where(mu == 1.0, cand, base + mu * d)  # (a step inside them all: as it is, bit for bit)


def safe_step(
    old: torch.Tensor,
    wanted: torch.Tensor,
    rule: int,
    low: torch.Tensor,
    high: torch.Tensor,
    max_step: float,
    min_separation: float,
    *,
    reference: torch.Tensor | None = None,
    remaining: torch.Tensor | None = None,
    continuous: bool = True,
    iterations: int = 30,
    halvings: int = 4,
    margin: float = SAFETY_MARGIN,
    project: bool = True,
    backtrack: bool = True,
) -> SafeStep:
    """Correct a step from ``old`` [E, N, D] toward ``wanted`` [E, N, D]: the new positions lie in
    the box [``low``, ``high``] ([E, D]), within ``max_step`` of ``old``, and keep the rule (see the
    module docstring).

    - Rule 3: the box is the next moving cell (:func:`moving_cell`); ``old`` is in the current one,
      pairwise safe; the fallback is the swarm translated as one.
    - Rules 1-2: the box is the corridor (at the epoch's end, the target cell); ``reference``
      [E, N, D] is each UAV's reference final (the epoch's start formation moved into the target
      cell: separated, inside it) and ``remaining`` [E] the steps left after this one: while steps
      remain every UAV stays within ``remaining * max_step`` of its reference final, so it can
      always reach it; the fallback is a step straight toward it (at the end: onto it). Rule 2
      keeps pairs apart at the epoch's end (``remaining == 0``) only, as the rule asks; mid-epoch
      they may pass close.

    The projection pushes pairs apart before the backtracking (at most ``iterations`` rounds, until
    no pair falls short); ``project=False`` skips it (the backtracking alone), ``backtrack=False``
    skips the backtracking (to measure the projection alone: a step may then still break the
    rule)."""
    rule = check_rule(rule)
    if old.shape != wanted.shape or old.dim() != 3:
        raise ValueError(
            f"safe_step: old and wanted must be [E, N, D] alike, got {tuple(old.shape)} and {tuple(wanted.shape)}"
        )
    for name, v in (("iterations", iterations), ("halvings", halvings)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise ValueError(f"safe_step: {name} must be an int >= 0, got {v!r}")
    step = max_step * (1.0 - 1e-6)  # inside the speed check's tolerance
    e, n, d = old.shape
    ones = torch.ones(e, n, dtype=old.dtype, device=old.device)
    if rule == 3:
        lo3, hi3 = low.unsqueeze(1), high.unsqueeze(1)
        # the fallback: the smallest translation of the whole swarm into the next moving cell
        need_lo, need_hi = lo3 - old.amin(1, keepdim=True), hi3 - old.amax(1, keepdim=True)
        v = torch.maximum(need_lo, need_hi.clamp_max(0.0))  # the value in [need_lo, need_hi] nearest 0
        fallback, reach, end = old + v, None, None
    else:
        if reference is None or remaining is None or reference.shape != old.shape:
            raise ValueError(
                f"safe_step: rule {rule} keeps each UAV within reach of its reference final: pass reference "
                f"[E, N, D] = {tuple(old.shape)} and remaining [E]"
            )
        # within reach of the reference while steps remain; at the epoch's end the target cell is the box
        radius = torch.where(remaining > 0, remaining.to(old.dtype) * step, 1e12).unsqueeze(-1)  # [E, 1]
        toward = reference - old
        length = torch.linalg.vector_norm(toward, dim=-1, keepdim=True)
        fallback = torch.where(length <= step, reference, old + toward * (step / length.clamp_min(1e-12)))
        reach, end = (reference, radius), remaining == 0
    q = _into(old, fallback, wanted, low, high, step, reach)
    if rule == 1:
        return SafeStep(q, ones, fallback)
    sep = min_separation * (1.0 + margin)
    a, b = pair_index(n, old.device)
    if project and iterations:
        ang = torch.arange(a.numel(), dtype=old.dtype, device=old.device) * 2.399963  # golden angle
        split = torch.stack([torch.cos(ang), torch.sin(ang)], -1)
        push = min_separation * (1.0 + margin + PROJECTION_MARGIN)
        # each round pushes only the environments the last one moved: the others' are converged
        idx = None
        for _ in range(iterations):
            qa, oa, lo_a, hi_a = (_pick(t, idx) for t in (q, old, low, high))
            box = ([lo_a[:, c : c + 1] for c in range(d)], [hi_a[:, c : c + 1] for c in range(d)])
            reach_a = None if reach is None else (_pick(reach[0], idx), _pick(reach[1], idx))
            pushed = push_apart(qa, a, b, push, box, 1, split, starts=oa if rule == 3 else None)
            pushed = _into(oa, _pick(fallback, idx), pushed, lo_a, hi_a, step, reach_a)
            if end is not None:
                pushed = torch.where(_pick(end, idx).view(-1, 1, 1), pushed, qa)
            moved = (pushed != qa).flatten(1).any(-1)
            if not bool(moved.any()):  # no pair falls short (or none can move): converged
                break
            if idx is None:
                q = pushed
            else:
                q[idx] = pushed
            where = moved.nonzero().squeeze(-1)
            idx = where if idx is None else idx[where]
    dq = q - fallback
    kept = ones
    if not backtrack:
        return SafeStep(q, kept, fallback)
    # each round checks only the environments whose last round found a pair breaking the rule: the
    # others' shares no longer change, nor their candidates (per environment, the same arithmetic)
    cand, active = None, None
    for r in range(halvings + n + 1):
        ka, qa, fa, da, oa = (_pick(t, active) for t in (kept, q, fallback, dq, old))
        ca = torch.where(ka.unsqueeze(-1) == 1.0, qa, fa + ka.unsqueeze(-1) * da)
        if active is None:
            cand = ca
        else:
            cand[active] = ca
        rows = check_collisions(torch.stack([oa, ca], 1), rule, sep, continuous=continuous, rtol=0.0, validate=False)
        bad = (rows.pair_rows < sep) & ((ka[:, a] > 0) | (ka[:, b] > 0))
        if end is not None:  # rule 2: the epoch's end only
            bad &= _pick(end, active).unsqueeze(-1)
        some = bad.any(-1)
        if not bool(some.any()):
            break
        where = some.nonzero().squeeze(-1)
        active = where if active is None else active[where]
        bad, ka = bad[where], ka[where]
        hit = torch.zeros(ka.shape, dtype=old.dtype, device=old.device)
        hit.index_add_(1, a, bad.to(old.dtype)).index_add_(1, b, bad.to(old.dtype))
        kept[active] = torch.where(hit > 0, ka * 0.5 if r < halvings else torch.zeros_like(ka), ka)
    return SafeStep(cand, kept, fallback)
