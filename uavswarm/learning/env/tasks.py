"""uavswarm.learning.env.tasks: what an episode asks of the swarm, over one batched core.

A task holds what differs between the environment's modes: the episode's length, the
observation's last part, how the jammers' paths are kept, the action's shape, the observation, and
the step. ``EnvConfig.mode`` names it in :data:`uavswarm.learning.env.core.TASKS`, the one table;
the per-agent task (:mod:`~uavswarm.learning.env.agents`) is one more class there.

- :class:`EpochTask` (``mode="epoch"``, as released): one decision per episode. Action: the N
  final positions in the target cell, normalised to [-1, 1]^D; the plan is the linear blend over
  the epoch's timeslots, moved within one epoch's reach of the starts (the speed limit), with the
  nulls at the (strongest) jammer; reward log10(1 + F) of the epoch, 0 on a violation of the rule.
  With ``safety_layer=True`` (rules 2-3) the planned finals pass through the collision repair
  (:func:`uavswarm.problems.epoch.repair_plan`) first, so no executed plan violates the rule.
- :class:`ClosedLoopTask` (``mode="timeslot"``): one step per timeslot. Action: a displacement per
  UAV in [-1, 1]^D times the speed limit's step (the vector clipped to that length, positions to the
  corridor and the altitude band), optionally the nulls too (``control_nulls``: azimuths, the
  actions times 180 degrees); reward log10(1 + F_t) at the new positions (``reward="epoch"``: the
  growth of log10(1 + the epoch's F), so an epoch returns the log of its fitness, as the epoch
  mode's); on a violation minus the epoch's rewards so far, so a failed epoch returns 0.
  Episodes last ``epochs_per_episode`` epochs; the corridor shifts by one cell per epoch, and at
  each epoch's end every UAV must be in the target cell (otherwise the epoch returns 0 and the
  episode ends), as must the rule-2 separation; a rule-3 violation (continuous over the step) ends
  it too. The horizon is a time-out. The observation ends with the epoch's phase in [-1, 1]. With
  ``safety_layer=True`` every step is corrected first
  (:func:`uavswarm.physics.geometry.safety.safe_step`): the UAVs stay in the cell moving from the
  start cell to the target cell, and no pair breaks the rule, so no epoch fails.

``step(core, actions)`` returns (reward [E], terminated [E], truncated [E], info) with info's
per-env ``fitness``, ``c_avg``, ``c_min`` and ``violation``.
"""

from __future__ import annotations

import torch

from uavswarm.physics.geometry import check_collisions
from uavswarm.physics.geometry.safety import safe_step, step_envelope
from uavswarm.problems.epoch import jammer_velocity, repair_plan, score_finals

__all__ = ["EpochTask", "ClosedLoopTask"]


class EpochTask:
    """One decision per episode: the epoch's plan (see the module docstring)."""

    name = "epoch"
    #: the observation's metrics are timeslot 0 of the plan the step scores (kept for the step)
    caches_first = True
    #: the jammers' path is drawn per epoch by the problem, not per episode at reset
    episode_path = False
    phase_dims = 0

    @staticmethod
    def episode_length(core) -> int:
        return 1

    @staticmethod
    def action_shape(core) -> tuple[int, ...]:
        return (core.num_actions,)

    @staticmethod
    def observe(core):
        return core.scenes.observation()

    @staticmethod
    def obs_dims(core) -> dict[str, int]:
        pol = core.scenes.obs_dim() + core.task.phase_dims
        return {"policy": pol, "critic": pol + 1 + core.n}

    @staticmethod
    def path_slots(core) -> int:
        return core.geometry.timeslots

    @staticmethod
    def episode_steps(steps, per_epoch: int, cfg_kwargs: dict) -> None:
        """gymnasium's ``max_episode_steps``: an episode is one decision (1 step)."""
        if steps != 1:
            raise ValueError(f"max_episode_steps={steps!r}: an epoch-mode episode is one decision (1 step)")

    @staticmethod
    def keeps_path(motion) -> bool:
        return motion.random

    @staticmethod
    def phase(core, t, dtype) -> list:
        return []

    @staticmethod
    def corridor_shift(core):
        return None

    @staticmethod
    def jammer_velocity(core) -> torch.Tensor:
        return jammer_velocity(core.problem())

    @staticmethod
    def step(core, actions):
        prob = core.problem()
        finals = prob.within_reach(core.finals_from_action(actions))  # the speed limit binds the plan
        if core.cfg.safety_layer and core.cfg.rule > 1:
            finals = repair_plan(prob, finals)
        sc = score_finals(prob, finals, first=core.first_metrics)
        reward = torch.log10(1.0 + sc.fitness) * sc.feasible
        core.pos[:] = finals
        # (an epoch episode ends here: these nulls are only read through state(), at the start jammers)
        core.nulls[:] = core.scenes.nulls_at(finals, core.jammer, core.power)
        core.t += 1
        core.first_metrics = None
        done = torch.ones(core.num_envs, dtype=torch.bool, device=core.device)
        info = {"fitness": sc.fitness, "c_avg": sc.c_avg, "c_min": sc.c_min, "violation": ~sc.feasible}
        return reward, done, torch.zeros_like(done), info


class ClosedLoopTask:
    """One step per timeslot, over ``epochs_per_episode`` epochs (see the module docstring)."""

    name = "timeslot"
    caches_first = False
    #: the jammers' whole episode is drawn at reset (a patrol goes on across epochs)
    episode_path = True
    phase_dims = 1

    @staticmethod
    def episode_length(core) -> int:
        return core.steps_per_epoch * core.cfg.epochs_per_episode

    action_shape = EpochTask.action_shape
    observe = EpochTask.observe
    obs_dims = EpochTask.obs_dims

    @staticmethod
    def path_slots(core) -> int:
        return core.max_episode_length + 1

    @staticmethod
    def episode_steps(steps, per_epoch: int, cfg_kwargs: dict) -> None:
        """gymnasium's ``max_episode_steps``: whole epochs of ``per_epoch`` steps, which sets
        ``epochs_per_episode`` in ``cfg_kwargs`` (a disagreeing one raises)."""
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < per_epoch or steps % per_epoch:
            raise ValueError(
                f"max_episode_steps={steps!r}: timeslot-mode episodes last whole epochs of {per_epoch} steps"
            )
        if cfg_kwargs.setdefault("epochs_per_episode", steps // per_epoch) != steps // per_epoch:
            raise ValueError(
                f"max_episode_steps={steps} disagrees with epochs_per_episode={cfg_kwargs['epochs_per_episode']}"
            )

    @staticmethod
    def keeps_path(motion) -> bool:
        return not motion.reactive

    @staticmethod
    def phase(core, t, dtype) -> list:
        return [((t % core.steps_per_epoch).to(dtype) / core.steps_per_epoch).unsqueeze(-1) * 2 - 1]

    @staticmethod
    def corridor_shift(core):
        return core.corridor_shift()

    @staticmethod
    def jammer_velocity(core) -> torch.Tensor:
        """Over the next timeslot (a reactive jammer's toward the swarm as it is now)."""
        return (core.scenes.jammers_next(core.pos) - core.jammer) / core.geometry.timeslot_s

    @staticmethod
    def arrive(core, old: torch.Tensor, new: torch.Tensor, shift: torch.Tensor) -> torch.Tensor:
        """``EnvConfig.arrival``: each UAV's x raised to at least the target cell's x_min less the
        epoch's remaining steps times the speed limit's step (after the epoch's last step: x_min
        itself), its other coordinates then shortened toward the old position so the step keeps
        the limit. Every epoch's start (in the start cell, within the epoch's reach of the target
        cell, as the geometry requires) meets the bound, and each step then can, so the raise is
        at most one step and no UAV misses the target cell."""
        g = core.geometry
        step = g.max_step_m
        left = core.steps_per_epoch - (core.t % core.steps_per_epoch + 1)  # steps left after this one
        bound = (g.target_cell.x_min + shift - left.to(new.dtype) * step).unsqueeze(-1)  # [E, 1]
        x = torch.maximum(new[..., 0], bound)
        dx = x - old[..., 0]
        rest = torch.sqrt(torch.clamp_min(step * step - dx * dx, 0.0))  # what the step leaves the others
        other = new[..., 1:] - old[..., 1:]
        length = torch.linalg.vector_norm(other, dim=-1)
        scale = torch.clamp_max(rest / length.clamp_min(1e-9), 1.0)
        return torch.cat([x.unsqueeze(-1), old[..., 1:] + other * scale.unsqueeze(-1)], -1)

    @staticmethod
    def step(core, actions):
        g, n, d = core.geometry, core.n, core.dims
        step = g.max_step_m
        disp = actions[:, : d * n].clamp(-1.0, 1.0).view(-1, n, d) * step
        length = torch.linalg.vector_norm(disp, dim=-1, keepdim=True)
        disp = disp * torch.clamp_max(step / length.clamp_min(1e-9), 1.0)
        shift = core.corridor_shift()
        lo = [g.start_cell.x_min + shift, torch.full_like(shift, g.start_cell.y_min)]
        hi = [g.target_cell.x_max + shift, torch.full_like(shift, g.target_cell.y_max)]
        if d == 3:  # the altitude band
            lo, hi = lo + [torch.full_like(shift, g.altitude_m[0])], hi + [torch.full_like(shift, g.altitude_m[1])]
        lo, hi = torch.stack(lo, -1).unsqueeze(1), torch.stack(hi, -1).unsqueeze(1)
        old = core.pos
        new = torch.maximum(torch.minimum(old + disp, hi), lo)
        if core.cfg.arrival:  # the target cell stays within reach of the epoch's remaining steps
            new = ClosedLoopTask.arrive(core, old, new, shift)
        if core.cfg.safety_layer:  # the corrected step: it keeps the rule and the target within reach
            low, high, ref, left = step_envelope(
                g, core.cfg.rule, core.t % core.steps_per_epoch + 1, shift, core.starts
            )
            new = safe_step(
                old,
                old + disp,
                core.cfg.rule,
                low,
                high,
                step,
                core.radio.min_separation_m,
                reference=ref,
                remaining=left,
                continuous=core.cfg.continuous_rule3,
            ).positions
        jam = core.scenes.jammers_next(old)  # the jammers at the new timeslot
        power = core.scenes.power_next(old, core.nulls, core.jammer)  # their power then (None: constant)
        if core.cfg.control_nulls:
            nulls = actions[:, d * n :].clamp(-1.0, 1.0) * 180.0
        else:
            nulls = core.scenes.nulls_at(new, jam, power)
        m = core.scenes.step_metrics(new, nulls, jam, power)
        phase = core.t % core.steps_per_epoch + 1  # timeslot reached, 1..5
        epoch_end = phase == core.steps_per_epoch
        violation = torch.zeros(core.num_envs, dtype=torch.bool, device=core.device)
        sep = core.radio.min_separation_m
        if core.cfg.rule == 3:
            rep = check_collisions(torch.stack([old, new], 1), 3, sep, continuous=core.cfg.continuous_rule3)
            violation |= rep.violated
        if core.cfg.rule == 2:
            violation |= epoch_end & check_collisions(new.unsqueeze(1), 2, sep).violated
        tx = g.target_cell.x_min + shift
        outside = epoch_end & (new[..., 0] < tx.unsqueeze(-1) - 1e-4).any(-1)  # the epoch's target not reached
        failed = violation | outside
        # a failed epoch returns 0, as the epoch mode's reward of a failed plan: its failing step
        # takes back the epoch's earlier rewards (otherwise failing at an epoch's end costs one step)
        if core.cfg.reward == "epoch":  # the growth of log10(1 + the epoch's F so far)
            per = core.steps_per_epoch + 1  # the epoch's timeslots, its start's included
            before = core.epoch_fsum
            if bool(torch.isnan(before).any()):  # an episode's start: its formation's F_0
                start = core.scenes.step_metrics(old, core.nulls, core.jammer, core.power).fitness
                before = torch.where(torch.isnan(before), start, before)
            after = before + m.fitness
            # what the epoch has paid so far is taken off (0 at its first step, which so pays its
            # start's share too): an epoch returns log10(1 + its F)
            gain = torch.log10(1.0 + after / per) - core.epoch_reward
            core.epoch_fsum[:] = torch.where(epoch_end, m.fitness, after)  # an epoch's end starts the next
        else:
            gain = torch.log10(1.0 + m.fitness)
        reward = torch.where(failed, -core.epoch_reward, gain)
        core.epoch_reward[:] = torch.where(failed | epoch_end, 0.0, core.epoch_reward + reward)
        core.pos[:] = new
        core.nulls[:] = nulls
        core.jammer[:] = jam
        if power is not None:
            core.power[:] = power
        core.t += 1
        core.starts[:] = torch.where(epoch_end.view(-1, 1, 1), new, core.starts)
        core.first_metrics = None
        horizon = core.t >= core.max_episode_length
        terminated = failed
        truncated = horizon & ~failed
        info = {"fitness": m.fitness, "c_avg": m.c_avg, "c_min": m.c_min, "violation": failed}
        return reward, terminated, truncated, info
