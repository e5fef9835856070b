"""uavswarm.learning.rl.cloning: behaviour cloning's warm start: the rows (:func:`bc_targets`, from a
GA data set or drawn scenes, epoch task or closed loop), the fit of the actor (:func:`behaviour_clone`,
MSE on the normalised actions, scheduled by :func:`bc_schedule`) and the check that PPO starts from
those weights (:func:`check_warm_start`)."""

from __future__ import annotations

import dataclasses

import numpy as np
import torch
from rsl_rl.runners import OnPolicyRunner
from tensordict import TensorDict

from uavswarm.learning.datasets import GADataset
from uavswarm.learning.env import SwarmEnvCore
from uavswarm.problems.epoch import EpochProblem, flown_powers

# ----------------------------------------------------------------------------------------------
# behaviour cloning


#: behaviour cloning on drawn scenes repeats every scene in all N! orderings of its UAVs up to
#: this N (the 24 of the paper's 4, as its discrete data sets do), in canonical order beyond
BC_ALL_ORDERINGS_UP_TO = 4


def _cloning_scenes(data, core: SwarmEnvCore) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The scenes of a data set's rows as cloning reads them: (jammers [M, J, D], starts [M, N, D],
    the teacher's finals [M, N, D]), float32 on the CPU. A GA data set's rows are the paper's scenes
    as stored (in all their orderings already); a data set of drawn scenes is checked against the
    environment's world and, with N <= ``BC_ALL_ORDERINGS_UP_TO`` UAVs, each scene comes in all N!
    orderings of its UAVs (the rows are stored in canonical order)."""
    import itertools

    from uavswarm.learning.world_datasets import WorldDataset
    from uavswarm.problems.worlds import feature_names

    if not isinstance(data, (GADataset, WorldDataset)):
        raise ValueError(f"bc_targets takes a GADataset or a WorldDataset, got {type(data).__name__}")
    f = torch.as_tensor(np.asarray(data.features), dtype=torch.float32)
    y = torch.as_tensor(np.asarray(data.targets), dtype=torch.float32)
    m, n, d = f.shape[0], core.n, core.dims
    if isinstance(data, GADataset):
        if core.world is not None:
            raise ValueError(
                f"a GA data set holds the paper's scenes; this environment flies the world {core.world.label!r}: "
                "clone a data set of that world's drawn scenes (WorldDataset)"
            )
        return f[:, :2].view(m, 1, 2), f[:, 2:].reshape(-1, n, 2), y.reshape(-1, n, 2)
    w = core.scenes.as_world()
    if core.motion is not None and core.motion.random:
        raise ValueError(
            f"motion {core.motion.name!r} is random and its data set keeps no paths: no behaviour "
            "cloning for it (set algo.bc=false)"
        )
    power = core.scenes.power_schedule
    if power is not None and power.random:
        raise ValueError(
            f"power schedule {power.name!r} is drawn at random and its data set keeps no draws: no behaviour "
            "cloning for it (set algo.bc=false)"
        )
    j = w.n_jammers
    if data.meta["feature_names"] != feature_names(w):
        raise ValueError(
            f"the data set's features {data.meta['feature_names'][:4]}... are not those of this "
            f"environment's world ({w.describe()})"
        )
    jam, starts, finals = f[:, : j * d].view(m, j, d), f[:, 2 * j * d :].view(m, n, d), y.view(m, n, d)
    if n <= BC_ALL_ORDERINGS_UP_TO:
        perms = torch.tensor(list(itertools.permutations(range(n))))
        k = perms.shape[0]
        starts, finals = starts[:, perms].reshape(m * k, n, d), finals[:, perms].reshape(m * k, n, d)
        jam = jam.repeat_interleave(k, 0)
    return jam, starts, finals


def bc_targets(data, core: SwarmEnvCore, max_rows: int | None = None, seed: int = 0):
    """Behaviour cloning's rows: (observations TensorDict [R], actions [R, num_actions]) on the
    core's device, from a GA data set (the paper's environment) or a data set of drawn scenes
    (:class:`uavswarm.learning.world_datasets.WorldDataset`: a world's, with the environment of that
    world, or the paper's own, ``WorldConfig.paper``, with the paper's environment). Each scene is
    observed as the environment observes it and the teacher's finals are the action: the finals
    themselves in the epoch task, the blend's steps in the closed loop (one row per timeslot).
    ``max_rows`` caps the rows (drawn with ``seed``; after the orderings' expansion). A data set of
    another world, or of a random motion (whose paths it does not keep), raises ``ValueError``."""
    jam, starts, finals = _cloning_scenes(data, core)
    m = starts.shape[0]
    if max_rows is not None and m > max_rows:
        idx = torch.randperm(m, generator=torch.Generator().manual_seed(seed))[:max_rows]
        jam, starts, finals, m = jam[idx], starts[idx], finals[idx], max_rows
    dev = core.device
    if core.task.episode_path:  # the closed loop: one row per timeslot of the plan flown as the blend
        obs, actions = _timeslot_targets(core, starts, jam, finals)
        if core.task.name == "agents":  # every UAV an agent: one row per agent and timeslot, its own step
            r, n = actions.shape[0], core.n
            obs = {k: v.reshape(r * n, -1) for k, v in obs.items()}
            actions = actions.reshape(r * n, -1)
        return TensorDict(
            {k: v.to(dev) for k, v in obs.items()}, batch_size=[actions.shape[0]], device=dev
        ), actions.to(dev)
    # the paper's environment observes the scenes itself (one jammer [M, 2]); a world's, a scratch core of M
    observer = core.scenes.observer(m)
    jam = core.scenes.scene_jammers(jam)
    obs = observer.observe_scenes(starts.to(observer.device), jam.to(observer.device))
    actions = observer.action_from_finals(finals.to(observer.device)).clamp(-1.0, 1.0)
    return TensorDict({k: v.to(dev) for k, v in obs.items()}, batch_size=[m], device=dev), actions.to(dev)


def _timeslot_targets(core: SwarmEnvCore, starts: torch.Tensor, jam: torch.Tensor, finals: torch.Tensor):
    """The closed loop's cloning rows of M planned scenes: the teacher's plan flown as the linear
    blend, one row per timeslot step k = 0..T-2 (M (T - 1) rows, scene-major): the state at
    timeslot k (positions, the jammers where they are then, each null at its strongest jammer, the
    epoch's phase) observed as the environment observes it, and the blend's step (final - start) /
    (T - 1) over the speed limit's 44.6 m as the action."""
    from uavswarm.physics.geometry import interpolate

    if core.world is None or core.cfg.epochs_per_episode != 1:
        raise ValueError(
            "closed-loop cloning rows are a world's one-epoch episodes (EnvConfig.world, epochs_per_episode=1)"
        )
    g, m, n, d = core.geometry, starts.shape[0], core.n, core.dims
    if core.num_actions != n * d:
        raise ValueError("closed-loop cloning rows: the teacher plans positions only (control_nulls=False)")
    steps = g.timeslots - 1
    traj = interpolate(starts, finals, g.timeslots)  # [M, T, N, D]
    prob = EpochProblem(
        starts,
        jam,
        core.cfg.rule,
        core.radio,
        g,
        links=core.cfg.links,
        continuous_rule3=core.cfg.continuous_rule3,
        jammer_motion=core.motion,
        jammer_power=core.scenes.power_schedule,
    )
    path = prob.jammers_at(traj.unsqueeze(1)).squeeze(1).expand(m, g.timeslots, *jam.shape[1:])  # [M, T, J, D]
    powers = flown_powers(prob, traj)  # [M, T, J] dB as the plan is flown (a reactive schedule's reaction too)
    k = torch.arange(steps).repeat(m)  # the step within the epoch, per row
    rows = torch.arange(m).repeat_interleave(steps)
    observer = SwarmEnvCore(dataclasses.replace(core.cfg, num_envs=m * steps, device="cpu"))
    # (the episode's path, kept for non-reactive motions: where the plan's jammers are)
    observer.set_scenes(
        starts[rows],
        path[rows, k],
        path[rows],
        pos=traj[rows, k],
        t=k,
        power_path=None if powers is None else powers[rows],
    )
    if observer.power is not None:  # (a reactive schedule keeps no path: its offsets at each row's timeslot)
        observer.power[:] = powers[rows, k]
        observer.nulls[:] = observer.scenes.nulls_at(observer.pos, observer.jammer, observer.power)
    actions = ((finals - starts) / steps / g.max_step_m)[rows].reshape(m * steps, n * d)
    return observer.observations(), actions.clamp(-1.0, 1.0)


def _bc_loss(actor, obs: TensorDict, actions: torch.Tensor, batch: int = 65536) -> float:
    with torch.no_grad():
        total = 0.0
        for s in range(0, actions.shape[0], batch):
            pred = actor(obs[s : s + batch])
            total += float(((pred - actions[s : s + batch]) ** 2).sum())
    return total / actions.numel()


#: a data set of fewer than this many full minibatches is small: cloning passes over it in this
#: many batches an epoch (a world's 2,000 scenes: 8 batches of 250) for at least ``bc_min_steps``
BC_MIN_BATCHES = 8


def bc_schedule(rows: int, epochs: int, batch: int, min_steps: int = 0) -> tuple[int, int]:
    """(epochs, minibatch) of behaviour cloning on ``rows`` rows. A set of ``BC_MIN_BATCHES`` full
    batches or more keeps ``epochs`` epochs of ``batch`` (the paper's sets: 300,000 rows in 74
    batches, 2,220 steps; the rule-2 drawn set, 96,000 rows in 24, 720 steps). A smaller set, where
    epochs x ceil(rows / batch) collapses (2,000 rows at 4,096: one step an epoch, 30 in all), goes
    in ``BC_MIN_BATCHES`` batches an epoch for at least ``min_steps`` steps: 2,000 rows, 250 epochs
    of 8 batches of 250."""
    if rows < 1:
        raise ValueError(f"behaviour cloning needs at least one row, got {rows}")
    if rows >= BC_MIN_BATCHES * batch:
        return epochs, batch
    batch = -(-rows // BC_MIN_BATCHES)
    per_epoch = -(-rows // batch)
    return max(epochs, -(-min_steps // per_epoch)), batch


def behaviour_clone(
    actor,
    obs: TensorDict,
    actions: torch.Tensor,
    *,
    epochs: int = 30,
    lr: float = 1e-3,
    batch: int = 4096,
    seed: int = 0,
    progress=None,
    min_steps: int = 0,
) -> list[float]:
    """Fit the actor's deterministic output to the actions (MSE) on the schedule of
    :func:`bc_schedule`; returns the loss before and after each epoch (len = that schedule's epochs + 1).
    ``progress(epoch, epochs, loss)`` is called after about 30 of the epochs, evenly spaced, and the last."""
    g = torch.Generator().manual_seed(seed)
    opt = torch.optim.Adam(actor.parameters(), lr=lr)
    losses = [_bc_loss(actor, obs, actions)]
    r = actions.shape[0]
    epochs, batch = bc_schedule(r, epochs, batch, min_steps)
    every = max(1, -(-epochs // 30))
    for ep in range(epochs):
        perm = torch.randperm(r, generator=g).to(actions.device)
        for s in range(0, r, batch):
            idx = perm[s : s + batch]
            loss = ((actor(obs[idx]) - actions[idx]) ** 2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        losses.append(_bc_loss(actor, obs, actions))
        if progress is not None and ((ep + 1) % every == 0 or ep + 1 == epochs):
            progress(ep + 1, epochs, losses[-1])
    return losses


def check_warm_start(
    runner: OnPolicyRunner, obs: TensorDict, actions: torch.Tensor, expected_loss: float, rtol: float = 1e-5
) -> float:
    """The imitation loss of the policy PPO will run must equal the behaviour-cloning loss."""
    policy = runner.get_inference_policy(device=str(actions.device))
    got = _bc_loss(policy, obs, actions)
    runner.alg.train_mode()
    if not np.isclose(got, expected_loss, rtol=rtol, atol=1e-9):
        raise RuntimeError(
            f"warm start did not arrive: PPO's policy has imitation loss {got:.6g}, "
            f"behaviour cloning ended at {expected_loss:.6g}"
        )
    return got
