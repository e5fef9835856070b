"""uavswarm.problems.epoch: what the algorithms solve, and the one way an epoch plan is scored.

An :class:`EpochProblem` holds S independent one-epoch problems (start positions, jammer, the
collision rule, radio and geometry). :func:`score_finals` scores candidate final positions
``[S, P, N, 2]`` for all of them at once: linear interpolation over the T timeslots, nulls at
the jammer, the mean fitness over the timeslots (t = 0 included) through
:func:`uavswarm.physics.radio.link_metrics`, and the collision rule through
:func:`uavswarm.physics.geometry.check_collisions`. The GA, the baselines, the supervised learners and
the environment all score through it.
The test inputs, grids and samplers of starts and jammers live in :mod:`uavswarm.problems.inputs`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import torch

from uavswarm.physics.antenna import ArrayAntenna
from uavswarm.physics.geometry import (
    CELL_TOL_M,
    Cell,
    GeometryConfig,
    check_collisions,
    check_rule,
    interpolate,
    repair_finals,
    speed_excess,
    speed_violations,
    within_reach,
)
from uavswarm.physics.jammers import Motion, Power, Static
from uavswarm.physics.radio import RadioConfig, check_coordinates, link_metrics, nulls_at_strongest

__all__ = [
    "EpochProblem",
    "Score",
    "score_finals",
    "score_flown",
    "score_trajectories",
    "computed_nulls",
    "repair_plan",
    "jammer_velocity",
    "outside_target",
]


@dataclass
class Score:
    """Scores of candidates [S, P]: mean fitness / C_avg / C_min over the epoch, feasibility
    under the rule and the violation (sum over pairs of the shortfall below the minimum
    separation, metres; 0 when feasible)."""

    fitness: torch.Tensor
    c_avg: torch.Tensor
    c_min: torch.Tensor
    feasible: torch.Tensor
    violation: torch.Tensor

    def rank_key(self) -> torch.Tensor:
        """Feasibility-first ranking: any feasible candidate outranks any infeasible one; among
        feasible ones by fitness, among infeasible ones by the smaller violation."""
        return torch.where(self.feasible, self.fitness, -1.0 - self.violation)


@dataclass
class EpochProblem:
    """S one-epoch problems: starts [S, N, 2] and the jammers, the rule and the models.

    ``jammer`` is where the jammers are at t = 0: [S, 2] (one jammer, the paper) or [S, J, 2].
    ``jammer_motion`` (a :mod:`uavswarm.physics.jammers` model; None: they stay) moves them over the
    epoch; ``jammer_path`` [S, T, J, 2] holds the positions at every timeslot of a motion drawn
    at random (``motion.path(..., generator=g)``), and is computed here for the deterministic
    models; a ``reactive`` motion's path follows each candidate plan and is computed when scored.
    Every UAV's null points at its strongest jammer at every timeslot (``radio.nulls_at_strongest``;
    with one jammer, at the jammer). ``optimise_nulls``: the planners choose the nulls too, as
    one offset per UAV from that bearing, held over the epoch (:func:`score_trajectories`'s
    ``null_offsets``; a plan without offsets keeps them at 0, the strongest jammer); pattern
    antennas in the plane (an array computes its own weights; 3-D nulls point in elevation too).
    """

    starts: torch.Tensor
    jammer: torch.Tensor
    rule: int = 1
    radio: RadioConfig = field(default_factory=lambda: RadioConfig.preset("standard"))
    geometry: GeometryConfig = field(default_factory=GeometryConfig)
    target_cell: Cell | None = None  # defaults to geometry.target_cell
    continuous_rule3: bool = True
    links: str = "routed"
    jammer_motion: Motion | None = None
    jammer_path: torch.Tensor | None = None
    optimise_nulls: bool = False
    #: how the jammers' power changes over the epoch (a :mod:`uavswarm.physics.jammers` power
    #: schedule; None: ``radio.jammer_power_dbm`` all along, the paper's); ``power_path`` [S, T, J]:
    #: the offsets (dB) at every timeslot of a schedule drawn at random, computed here for the
    #: deterministic ones; a ``reactive`` schedule follows each candidate plan, computed when scored
    jammer_power: Power | None = None
    power_path: torch.Tensor | None = None

    def __post_init__(self) -> None:
        self.rule = check_rule(self.rule)
        if not isinstance(self.optimise_nulls, bool):
            raise ValueError(f"optimise_nulls must be true or false, got {self.optimise_nulls!r}")
        if self.optimise_nulls and (self.geometry.dims == 3 or isinstance(self.radio.uav_antenna, ArrayAntenna)):
            raise ValueError(
                "optimise_nulls: the null offsets are azimuths of a pattern antenna in the plane; "
                + (
                    "3-D nulls point at the jammer in elevation too"
                    if self.geometry.dims == 3
                    else "an ArrayAntenna computes its own weights"
                )
            )
        d = self.geometry.dims  # 3 with an altitude band (3-D flight), 2 in the plane
        if self.starts.dim() != 3 or self.starts.shape[-1] != d:
            raise ValueError(
                f"starts must have shape [S, N, {d}] (geometry.altitude_m = {self.geometry.altitude_m}), "
                f"got {tuple(self.starts.shape)}"
            )
        s, t = self.starts.shape[0], self.geometry.timeslots
        if (
            self.jammer.shape[:1] != (s,)
            or self.jammer.shape[-1:] != (d,)
            or self.jammer.dim() not in (2, 3)
            or self.jammer.dim() == 3
            and self.jammer.shape[1] < 1
        ):
            raise ValueError(
                f"jammer must have shape [S, {d}] or [S, J, {d}] with S = {s}, got {tuple(self.jammer.shape)}"
            )
        check_coordinates(self.starts, "starts")
        if not bool(torch.isfinite(self.jammer).all()):
            raise ValueError("jammer contains NaN or infinite values")
        if self.target_cell is None:
            self.target_cell = self.geometry.target_cell
        motion = self.jammer_motion
        if motion is not None and not isinstance(motion, Motion):
            raise TypeError(
                f"jammer_motion must be a uavswarm.physics.jammers motion model or None, got {type(motion).__name__}"
            )
        if self.jammer_path is None and motion is not None and not motion.reactive and not isinstance(motion, Static):
            self.jammer_path = motion.path(self.jammers(), t, self.geometry.timeslot_s)  # random ones raise here
        if self.jammer_path is not None:
            if motion is not None and motion.reactive:
                raise ValueError("a reactive jammer's path follows the plan: pass jammer_path=None")
            want = (s, t, self.n_jammers, d)
            if tuple(self.jammer_path.shape) != want:
                raise ValueError(
                    f"jammer_path must have shape [S, T, J, {d}] = {want}, got {tuple(self.jammer_path.shape)}"
                )
            if not bool(torch.isfinite(self.jammer_path).all()):
                raise ValueError("jammer_path contains NaN or infinite values")
            if not torch.allclose(self.jammer_path[:, 0], self.jammers().to(self.jammer_path.dtype), atol=1e-4):
                raise ValueError("jammer_path[:, 0] must be the jammers' start positions (jammer)")
        power = self.jammer_power
        if power is not None and not isinstance(power, Power):
            raise TypeError(
                f"jammer_power must be a uavswarm.physics.jammers power schedule or None, got {type(power).__name__}"
            )
        if power is not None and power.constant_zero and self.power_path is None:
            self.jammer_power = power = None  # 0 dB all along: the paper's jammer
        if self.power_path is None and power is not None and not power.reactive:
            if power.random:
                raise ValueError(
                    f"power schedule {power.name!r} is drawn at random: pass power_path=power.offsets(..., generator=g)"
                )
            self.power_path = power.offsets(s, self.n_jammers, t, self.geometry.timeslot_s, dtype=self.starts.dtype)
        if self.power_path is not None:
            if power is not None and power.reactive:
                raise ValueError("a reactive power schedule follows the plan: pass power_path=None")
            want = (s, t, self.n_jammers)
            if tuple(self.power_path.shape) != want:
                raise ValueError(f"power_path must have shape [S, T, J] = {want}, got {tuple(self.power_path.shape)}")
            if not bool(torch.isfinite(self.power_path).all()):
                raise ValueError("power_path contains NaN or infinite values")

    @property
    def n_scenarios(self) -> int:
        return self.starts.shape[0]

    @property
    def n_uavs(self) -> int:
        return self.starts.shape[1]

    @property
    def n_jammers(self) -> int:
        return 1 if self.jammer.dim() == 2 else self.jammer.shape[1]

    @property
    def paper_jammer(self) -> bool:
        """One static jammer, as in the paper (what the exhaustive search and the learners assume)."""
        return (
            self.jammer.dim() == 2
            and self.jammer_path is None
            and (self.jammer_motion is None or isinstance(self.jammer_motion, Static))
            and self.jammer_power is None
            and self.power_path is None
        )

    def jammers(self) -> torch.Tensor:
        """The jammers' start positions [S, J, 2]."""
        return self.jammer.unsqueeze(1) if self.jammer.dim() == 2 else self.jammer

    def jammers_at(self, traj: torch.Tensor) -> torch.Tensor:
        """Where the jammers are while the candidate trajectories [S, P, T, N, 2] are flown:
        [S, P, T, J, 2] for a reactive motion, [S, 1, T | 1, J, 2] otherwise (broadcasting)."""
        s = self.n_scenarios
        jam = self.jammers().to(traj.device, traj.dtype)
        if self.jammer_motion is not None and self.jammer_motion.reactive:
            return self.jammer_motion.path(jam, traj.shape[2], self.geometry.timeslot_s, swarm=traj)
        if self.jammer_path is not None:
            return self.jammer_path.to(traj.device, traj.dtype)[:, None, : traj.shape[2]]
        return jam.view(s, 1, 1, *jam.shape[-2:])

    def within_reach(self, finals: torch.Tensor) -> torch.Tensor:
        """Finals [S, N, D] (or candidates [S, P, N, D]) moved where the speed limit lets a linear
        blend from the starts reach them, inside the target cell (and altitude band)
        (:func:`uavswarm.physics.geometry.within_reach`); finals already within reach are kept bit for bit."""
        starts = self.starts.to(finals.device, finals.dtype)
        if finals.dim() == 4:
            starts = starts.unsqueeze(1)
        lo, hi = self.geometry.bounds(self.target_cell)
        return within_reach(starts, finals, self.geometry.max_displacement_m, lo, hi)

    def powers(self, timeslots: int | None = None, dtype=None, device=None) -> torch.Tensor | None:
        """The jammers' power offsets [S, 1, T, J] dB (broadcast over candidates) of a schedule that
        does not react to the plan; None for the paper's jammer (and a reactive schedule, which
        the scorer follows per plan)."""
        if self.power_path is None:
            return None
        return self.power_path[:, None, :timeslots].to(device or self.starts.device, dtype or self.starts.dtype)

    def subset(self, index) -> EpochProblem:
        return dataclasses.replace(
            self,
            starts=self.starts[index],
            jammer=self.jammer[index],
            jammer_path=None if self.jammer_path is None else self.jammer_path[index],
            power_path=None if self.power_path is None else self.power_path[index],
        )


def _problem_metrics(problem: EpochProblem, pos, nulls, jam, power):
    """The scorer's one call of the kernel: the problems' radio and links, every jammer, the
    power offsets ``power`` (dB, or None), fitness and capacities only."""
    return link_metrics(
        pos,
        nulls,
        jam,
        problem.radio,
        problem.links,
        multi_jammer=True,
        validate=False,
        keep_links=False,
        jammer_power_db=power,
    )


def score_trajectories(
    problem: EpochProblem,
    traj: torch.Tensor,
    *,
    nulls: torch.Tensor | None = None,
    skip_first=None,
    linear: bool = False,
    null_offsets: torch.Tensor | None = None,
) -> Score:
    """Score full trajectories [S, P, T, N, 2] under the problem's rule.

    ``nulls`` [S, P, T, N] degrees; None points every null at the UAV's strongest jammer (with
    one jammer, at the jammer), turned by ``null_offsets`` [S, P, N] degrees when given (each
    UAV's offset held over the epoch: the planners' genes of a problem with ``optimise_nulls``).
    ``skip_first``: the metrics (fitness, c_avg, c_min) of timeslot
    0, [S] each, when every candidate shares the start positions and the computed nulls (the
    jammers are at their start positions at t = 0 whatever the plan); timeslot 0 is then not
    recomputed P times.
    ``linear``: the trajectories are linear blends from start to final (every UAV moves at a
    constant velocity over the epoch), so the relative motion of every pair is linear too and
    its continuous closest approach over the epoch is that of the single segment start -> final.
    """
    s, p, t = traj.shape[:3]
    check_coordinates(traj, "trajectories")
    jam = problem.jammers_at(traj)  # [S, P | 1, T | 1, J, 2]
    if null_offsets is not None and (nulls is not None or skip_first is not None):
        raise ValueError("null_offsets turn the computed nulls: pass neither nulls nor skip_first with them")
    if skip_first is not None and nulls is not None:
        raise ValueError("skip_first assumes the computed nulls (at the strongest jammer); pass one or the other")
    if problem.jammer_power is not None and problem.jammer_power.reactive:
        fit, ca, cm = _reactive_power_metrics(problem, traj, jam, nulls, null_offsets)[:3]
    else:
        pw = problem.powers(t, traj.dtype, traj.device)  # [S, 1, T, J] or None
        if null_offsets is not None:
            nulls = nulls_at_strongest(traj, jam, problem.radio, jammer_power_db=pw) + null_offsets.to(
                traj.dtype
            ).unsqueeze(2)
        body = traj[:, :, 1:] if skip_first is not None else traj
        if skip_first is not None and jam.shape[2] > 1:
            jam = jam[:, :, 1:]
        if skip_first is not None and pw is not None:
            pw = pw[:, :, 1:]
        m = _problem_metrics(problem, body, "strongest" if nulls is None else nulls, jam, pw)
        if skip_first is not None:
            f0, a0, c0 = (x.view(s, 1) for x in skip_first)
            fit, ca, cm = ((x0 + x.sum(-1)) / t for x0, x in ((f0, m.fitness), (a0, m.c_avg), (c0, m.c_min)))
        else:
            fit, ca, cm = m.fitness.mean(-1), m.c_avg.mean(-1), m.c_min.mean(-1)
    span = traj[:, :, [0, -1]] if linear and problem.rule == 3 and problem.continuous_rule3 else traj
    rep = check_collisions(
        span, problem.rule, problem.radio.min_separation_m, continuous=problem.continuous_rule3, validate=False
    )
    feasible, violation = ~rep.violated, rep.shortfall()
    # the speed limit binds under every rule: a plan with a step beyond it breaks the epoch's
    # rules as a collision does (its excess in metres adds to the violation)
    step = problem.geometry.max_step_m
    fast = speed_violations(traj[:, :, [0, 1]] if linear else traj, step)
    if bool(fast.any()):
        excess = speed_excess(traj, step)
        feasible, violation = feasible & ~fast, violation + torch.where(fast, excess, torch.zeros_like(excess))
    return Score(fit, ca, cm, feasible, violation)


def _reactive_power_metrics(problem: EpochProblem, traj, jam, nulls=None, null_offsets=None):
    """A reactive power schedule over the trajectories [S, P, T, N, D]: timeslot by timeslot, the
    metrics at the jammers' current power, then the schedule's reaction to that timeslot's C_min.
    Returns the timeslots' mean (fitness, c_avg, c_min) [S, P] and the offsets [S, P, T, J] dB."""
    s, p, t = traj.shape[:3]
    power = problem.jammer_power
    off = torch.zeros(s, p, problem.n_jammers, dtype=traj.dtype, device=traj.device)
    fit, ca, cm, offs = [], [], [], []
    for k in range(t):
        jk = jam[:, :, k if jam.shape[2] > 1 else 0]
        if null_offsets is not None:
            nk = nulls_at_strongest(traj[:, :, k], jk, problem.radio, jammer_power_db=off) + null_offsets.to(traj.dtype)
        else:
            nk = "strongest" if nulls is None else nulls[:, :, k]
        m = _problem_metrics(problem, traj[:, :, k], nk, jk, off)
        fit.append(m.fitness), ca.append(m.c_avg), cm.append(m.c_min), offs.append(off)
        off = power.react(off, m.c_min)
    return (*(torch.stack(x, -1).mean(-1) for x in (fit, ca, cm)), torch.stack(offs, 2))


def flown_powers(problem: EpochProblem, traj: torch.Tensor, nulls: torch.Tensor | None = None) -> torch.Tensor | None:
    """The jammers' power offsets [S, T, J] dB while trajectories [S, T, N, D] are flown (a reactive
    schedule's as it reacts to them); None for the paper's jammer."""
    if problem.jammer_power is not None and problem.jammer_power.reactive:
        jam = problem.jammers_at(traj.unsqueeze(1))
        n = None if nulls is None else nulls.unsqueeze(1)
        return _reactive_power_metrics(problem, traj.unsqueeze(1), jam, n)[3].squeeze(1)
    pw = problem.powers(traj.shape[1], traj.dtype, traj.device)
    return None if pw is None else pw.squeeze(1)


def score_flown(problem: EpochProblem, traj: torch.Tensor, *, nulls: torch.Tensor | None = None) -> Score:
    """Score flown trajectories [S, T, N, D], one position per timeslot (a closed loop's: not a
    linear blend, so rule 3 checks every timeslot's segment): :func:`score_trajectories`, and a
    trajectory whose last positions are not all in the target cell (and the altitude band) breaks
    the epoch's rule too, as the closed-loop environment ends such an episode (returning 0).
    ``nulls`` [S, T, N] degrees (controlled nulls); None: at each UAV's strongest jammer."""
    if traj.dim() != 4 or traj.shape[0] != problem.n_scenarios or traj.shape[1] != problem.geometry.timeslots:
        raise ValueError(
            f"flown trajectories must have shape [S, T, N, D] with S = {problem.n_scenarios}, "
            f"T = {problem.geometry.timeslots}, got {tuple(traj.shape)}"
        )
    sc = score_trajectories(problem, traj.unsqueeze(1), nulls=None if nulls is None else nulls.unsqueeze(1))
    arrived = outside_target(problem, traj[:, -1]).amax(-1) <= CELL_TOL_M
    return Score(sc.fitness[:, 0], sc.c_avg[:, 0], sc.c_min[:, 0], sc.feasible[:, 0] & arrived, sc.violation[:, 0])


def outside_target(problem: EpochProblem, last: torch.Tensor) -> torch.Tensor:
    """How far each UAV's last position [..., N, D] lies outside the target cell (and the altitude
    band), metres [..., N]: the largest of its coordinates' distances past the cell's edges, 0 inside."""
    lo, hi = (
        torch.tensor(b, dtype=last.dtype, device=last.device) for b in problem.geometry.bounds(problem.target_cell)
    )
    return torch.maximum(lo - last, last - hi).clamp_min(0.0).amax(-1)


def repair_plan(
    problem: EpochProblem, finals: torch.Tensor, *, iterations: int = 60, blend_steps: int = 20
) -> torch.Tensor:
    """The problems' finals [S, N, D] (or candidates [S, P, N, D]) through the safety layer
    (:func:`geometry.repair_finals` under their rule, target cell, separation and rule-3 check;
    the fallback is the formation translated by the geometry's corridor shift). Rule 1: clipped
    to the cell. ``iterations`` / ``blend_steps``: the push-apart rounds and the fallback's grid
    (``blend_steps=0``: none; the planners' repair of their candidates). In 3-D the finals stay
    in the altitude band too. The result is within the speed limit's reach of the starts
    (:meth:`EpochProblem.within_reach`)."""
    starts = problem.starts.to(finals.device, finals.dtype)
    if finals.dim() == 4:  # candidates [S, P, N, 2]
        starts = starts.unsqueeze(1).expand_as(finals)
    fixed = repair_finals(
        starts,
        finals,
        problem.rule,
        problem.target_cell,
        problem.radio.min_separation_m,
        timeslots=problem.geometry.timeslots,
        continuous=problem.continuous_rule3,
        corridor_shift=problem.geometry.corridor_shift_m,
        iterations=iterations,
        blend_steps=blend_steps,
        altitude_m=problem.geometry.altitude_m if problem.geometry.dims == 3 else None,
    )
    return problem.within_reach(fixed)


def jammer_velocity(problem: EpochProblem) -> torch.Tensor:
    """Each jammer's velocity over the first timeslot [S, J, D] (m/s; a reactive jammer's as if
    the swarm hovered at its starts): what an observer of the jammers sees at t = 0."""
    s, n, d = problem.n_scenarios, problem.n_uavs, problem.geometry.dims
    hover = problem.starts.view(s, 1, 1, n, d).expand(s, 1, problem.geometry.timeslots, n, d)
    path = problem.jammers_at(hover)[:, 0]  # [S, T | 1, J, D]
    if path.shape[1] == 1:
        return torch.zeros_like(problem.jammers().to(problem.starts.dtype))
    return (path[:, 1] - path[:, 0]) / problem.geometry.timeslot_s


def computed_nulls(problem: EpochProblem, traj: torch.Tensor) -> torch.Tensor:
    """The nulls the scorer uses for trajectories [S, T, N, 2]: each UAV's strongest jammer, [S, T, N] degrees."""
    jam = problem.jammers_at(traj.unsqueeze(1)).squeeze(1)  # [S, T | 1, J, 2]
    return nulls_at_strongest(traj, jam, problem.radio, jammer_power_db=flown_powers(problem, traj))


def start_metrics(problem: EpochProblem, dtype, device) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    starts = problem.starts.to(device, dtype)
    jam = problem.jammers().to(device, dtype)  # at t = 0 every motion model is at its start
    pw = problem.powers(1, dtype, device)  # (a reactive schedule starts at 0 dB)
    m = _problem_metrics(problem, starts, "strongest", jam, None if pw is None else pw[:, 0, 0])
    return m.fitness, m.c_avg, m.c_min


def score_finals(
    problem: EpochProblem,
    finals: torch.Tensor,
    *,
    first=None,
    nulls: torch.Tensor | None = None,
    null_offsets: torch.Tensor | None = None,
) -> Score:
    """Score candidate finals [S, P, N, 2] (or [S, N, 2]) of the one-epoch problems. Finals outside
    the target cell (beyond ``CELL_TOL_M``) break the epoch, as they do for :func:`score_flown`:
    infeasible, their metres outside added to the violation.

    ``first``: (fitness, c_avg, c_min) [S] of the start formation with the nulls at the jammer,
    when the caller has them already (the environment's observation computes them). ``nulls``:
    the null directions [S, P, T, N] (or [S, T, N]) in degrees; None points them at the jammer.
    ``null_offsets`` [S, P, N] (or [S, N]): each UAV's null turned from its strongest jammer.
    """
    squeeze = finals.dim() == 3
    if squeeze:
        finals = finals.unsqueeze(1)
    d = problem.geometry.dims
    if finals.dim() != 4 or finals.shape[0] != problem.n_scenarios or finals.shape[2:] != (problem.n_uavs, d):
        raise ValueError(
            f"finals must have shape [S, P, N, {d}] with S = {problem.n_scenarios}, N = {problem.n_uavs}, "
            f"got {tuple(finals.shape)}"
        )
    traj = interpolate(problem.starts.to(finals.device, finals.dtype).unsqueeze(1), finals, problem.geometry.timeslots)
    if null_offsets is not None:
        off = null_offsets.unsqueeze(1) if squeeze else null_offsets
        sc = score_trajectories(problem, traj, null_offsets=off, linear=True)
    elif nulls is not None:
        nulls = nulls.to(traj.device, traj.dtype)
        sc = score_trajectories(problem, traj, nulls=nulls.unsqueeze(1) if squeeze else nulls, linear=True)
    else:
        sc = score_trajectories(
            problem, traj, skip_first=first or start_metrics(problem, finals.dtype, finals.device), linear=True
        )
    # finals outside the target cell break the epoch, as a flown epoch that misses it (score_flown)
    # (no test of any(): no device sync in the searches' inner loop; a plan inside adds 0 m)
    off = outside_target(problem, finals)
    missed = off.amax(-1) > CELL_TOL_M
    sc = Score(
        sc.fitness, sc.c_avg, sc.c_min, sc.feasible & ~missed, sc.violation + torch.where(missed, off.sum(-1), 0.0)
    )
    if squeeze:
        sc = Score(*(x.squeeze(1) for x in (sc.fitness, sc.c_avg, sc.c_min, sc.feasible, sc.violation)))
    return sc
