"""uavswarm.learning.rl: PPO from rsl-rl on the swarm environment, with a behaviour-cloning warm start.

- :func:`train_cfg` builds rsl-rl's runner configuration from a :class:`PPOConfig`;
- :func:`bc_targets` turns a GA data set or a data set of drawn scenes (a world's, or the paper's
  own) into (observation, action) pairs of the environment; :func:`behaviour_clone` fits the
  runner's actor to them (MSE on the normalised finals) and :func:`check_warm_start` verifies that
  PPO really starts from those weights (the released code's pretraining loaded nothing: its key
  names did not match);
- :func:`train_ppo` runs PPO on random scenes (after the paper's optional phase 1 on a fixed
  start and jammer) with checkpoints, resume, TorchScript export of the inference policy,
  tensorboard (and optional offline W&B) logs, a reward-curve figure (``plots.reward_curve``)
  and, given test problems, the learning curve of the executed plans;
- :func:`policy_finals` plans with a trained policy for one-epoch problems; :func:`executed_finals`
  is what it executes (through the safety layer it trained in).
"""

from __future__ import annotations

import dataclasses
import os
import time
import types
from dataclasses import dataclass, field

import numpy as np
import torch
from rsl_rl.runners import OnPolicyRunner
from rsl_rl.utils.wandb_log_writer import WandbLogWriter
from tensordict import TensorDict

from uavswarm._checks import require_ints
from uavswarm._io import atomic_json, atomic_torch_save, atomic_write, read_artifact
from uavswarm.learning.datasets import GADataset
from uavswarm.learning.env import EnvConfig, RslRlVecEnv, SwarmEnvCore
from uavswarm.problems import plots
from uavswarm.problems.epoch import EpochProblem, repair_plan, score_finals, score_flown

__all__ = [
    "PPOConfig",
    "train_cfg",
    "make_runner",
    "bc_targets",
    "behaviour_clone",
    "check_warm_start",
    "train_ppo",
    "TrainResult",
    "policy_finals",
    "executed_finals",
    "executed_score",
    "closed_loop",
    "load_policy",
]


@dataclass
class PPOConfig:
    """PPO and training settings (the environment, epoch or timeslot mode, is the EnvConfig's)."""

    hidden_dims: tuple = (128, 128)
    activation: str = "elu"
    init_std: float = 0.1
    learning_rate: float = 3e-4
    #: 4 epochs x 2 mini-batches (rsl-rl's default is 5 x 4): the same time to quality in fewer
    #: gradient steps, ~1.4x the PPO steps/s on 2 CPU cores (benchmarks/env.py)
    num_learning_epochs: int = 4
    num_mini_batches: int = 2
    clip_param: float = 0.2
    entropy_coef: float = 0.0
    gamma: float = 0.99
    lam: float = 0.95
    desired_kl: float = 0.01
    schedule: str = "adaptive"
    num_steps_per_env: int = 4
    #: phase 1 (the paper's): iterations on one fixed start and jammer before the random ones;
    #: off by default (PPO from a drawn-scene warm start gains nothing from it; 50 is the paper's)
    iterations_fixed: int = 0
    iterations_random: int = 200  # phase 2: random starts and jammers
    save_interval: int = 50
    logger: str = "tensorboard"  # tensorboard | wandb | none
    wandb_project: str = "uavswarm"
    bc_epochs: int = 30
    bc_lr: float = 1e-3
    bc_batch: int = 4096
    #: behaviour cloning on a small data set (under ``BC_MIN_BATCHES`` full batches: a world's
    #: 2,000 scenes) takes at least this many gradient steps in smaller batches (:func:`bc_schedule`);
    #: the paper's sets keep ``bc_epochs`` epochs of ``bc_batch``
    bc_min_steps: int = 2000
    #: behaviour cloning on at most this many rows of the data set (drawn with the seed); None: all
    bc_rows: int | None = 300_000
    seed: int = 0

    def __post_init__(self) -> None:
        if self.logger not in ("tensorboard", "wandb", "none"):
            raise ValueError(f"PPOConfig.logger must be 'tensorboard', 'wandb' or 'none', got {self.logger!r}")
        require_ints(self, ("iterations_fixed", "iterations_random", "bc_epochs", "bc_min_steps"), 0)
        require_ints(
            self, ("num_steps_per_env", "num_learning_epochs", "num_mini_batches", "save_interval", "bc_batch")
        )
        require_ints(self, ("bc_rows",), allow_none=True)
        for key in ("init_std", "learning_rate", "bc_lr"):
            v = getattr(self, key)
            if not (isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0):
                raise ValueError(f"PPOConfig.{key} must be a number > 0, got {v!r}")


def train_cfg(cfg: PPOConfig) -> dict:
    """rsl-rl's runner configuration (a plain dict)."""
    logger = {
        "tensorboard": "tensorboard",
        "none": "tensorboard",
        "wandb": {"class_name": "uavswarm.learning.rl:RunWandbWriter", "project_name": cfg.wandb_project},
    }[cfg.logger]
    return {
        "num_steps_per_env": cfg.num_steps_per_env,
        "save_interval": cfg.save_interval,
        "obs_groups": {"actor": ["policy"], "critic": ["critic"]},
        "logger": logger,
        "check_for_nan": True,
        "algorithm": {
            "class_name": "PPO",
            "num_learning_epochs": cfg.num_learning_epochs,
            "num_mini_batches": cfg.num_mini_batches,
            "clip_param": cfg.clip_param,
            "gamma": cfg.gamma,
            "lam": cfg.lam,
            "value_loss_coef": 1.0,
            "entropy_coef": cfg.entropy_coef,
            "learning_rate": cfg.learning_rate,
            "max_grad_norm": 1.0,
            "use_clipped_value_loss": True,
            "schedule": cfg.schedule,
            "desired_kl": cfg.desired_kl,
        },
        "actor": {
            "class_name": "MLPModel",
            "hidden_dims": list(cfg.hidden_dims),
            "activation": cfg.activation,
            "obs_normalization": False,
            "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": cfg.init_std},
        },
        "critic": {
            "class_name": "MLPModel",
            "hidden_dims": list(cfg.hidden_dims),
            "activation": cfg.activation,
            "obs_normalization": False,
        },
    }


class RunWandbWriter(WandbLogWriter):
    """rsl-rl's W&B writer, made to span both PPO phases: one W&B run per training, its files
    under the training's log folder (the Hydra run directory). rsl-rl opens a writer at the start
    of every ``learn`` and stops it at the end; this one joins the run already open and leaves
    it open, and :func:`train_ppo` finishes it."""

    def __init__(self, log_dir: str, project_name: str) -> None:
        import wandb
        from torch.utils.tensorboard import SummaryWriter

        SummaryWriter.__init__(self, log_dir, flush_secs=10)
        self.logged_videos: set[str] = set()
        if wandb.run is None:
            os.makedirs(log_dir, exist_ok=True)
            wandb.init(
                project=project_name,
                entity=os.environ.get("WANDB_USERNAME"),
                dir=log_dir,
                name=os.path.basename(os.path.normpath(log_dir)),
                config={"log_dir": log_dir},
            )

    def stop(self) -> None:
        self.flush()

    @staticmethod
    def finish() -> None:
        import wandb

        if wandb.run is not None:
            wandb.finish()


def make_runner(env: RslRlVecEnv, cfg: PPOConfig, log_dir: str | None = None) -> OnPolicyRunner:
    torch.manual_seed(cfg.seed)
    runner = OnPolicyRunner(
        env, train_cfg(cfg), log_dir=None if cfg.logger == "none" else log_dir, device=str(env.device)
    )
    runner.save = types.MethodType(_atomic_save, runner)  # rsl-rl's periodic checkpoints, written atomically
    return runner


def _atomic_save(runner: OnPolicyRunner, path: str, infos: dict | None = None) -> None:
    """``OnPolicyRunner.save`` with the checkpoint written to a temporary file and renamed."""
    saved = runner.alg.save()
    saved["iter"], saved["infos"] = runner.current_learning_iteration, infos
    atomic_torch_save(path, saved)
    runner.logger.save_model(path, runner.current_learning_iteration)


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
    from uavswarm.problems.worlds import WorldConfig, feature_names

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
    w = core.world if core.world is not None else WorldConfig.paper(core.geometry)
    if core.motion is not None and core.motion.random:
        raise ValueError(
            f"motion {core.motion.name!r} is random and its data set keeps no paths: no behaviour "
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
        return TensorDict(
            {k: v.to(dev) for k, v in obs.items()}, batch_size=[actions.shape[0]], device=dev
        ), actions.to(dev)
    # the paper's environment observes the scenes itself (one jammer [M, 2]); a world's, a scratch core of M
    observer = core if core.world is None else SwarmEnvCore(dataclasses.replace(core.cfg, num_envs=m, device="cpu"))
    jam = jam[:, 0] if core.world is None else jam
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
    )
    path = prob.jammers_at(traj.unsqueeze(1)).squeeze(1).expand(m, g.timeslots, *jam.shape[1:])  # [M, T, J, D]
    k = torch.arange(steps).repeat(m)  # the step within the epoch, per row
    rows = torch.arange(m).repeat_interleave(steps)
    observer = SwarmEnvCore(dataclasses.replace(core.cfg, num_envs=m * steps, device="cpu"))
    # (the episode's path, kept for non-reactive motions: where the plan's jammers are)
    observer.set_scenes(starts[rows], path[rows, k], path[rows], pos=traj[rows, k], t=k)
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


# ----------------------------------------------------------------------------------------------
# training


@dataclass
class TrainResult:
    runner: OnPolicyRunner
    history: list  # per env step: (mean reward, mean log10(1 + F), violation rate)
    bc_losses: list
    checkpoint: str | None
    policy_path: str | None
    curve_path: str | None
    seconds: float
    extras: dict = field(default_factory=dict)
    #: the learning curve on ``eval_problem`` (see :func:`train_ppo`); empty without one
    eval_curve: list = field(default_factory=list)


def _phase_env(env_cfg: EnvConfig, fixed: bool) -> RslRlVecEnv:
    return RslRlVecEnv(dataclasses.replace(env_cfg, random_starts=not fixed, random_jammer=not fixed))


def train_ppo(
    env_cfg: EnvConfig,
    cfg: PPOConfig = PPOConfig(),
    *,
    bc_data=None,
    log_dir: str | None = None,
    resume: str | None = None,
    progress=print,
    eval_problem: EpochProblem | None = None,
    eval_interval: int = 25,
) -> TrainResult:
    """PPO (the paper's optional phase 1 on a fixed start and jammer, then random scenes),
    optionally warm-started by behaviour cloning on a data set: a discrete GA data set
    (:class:`uavswarm.learning.datasets.GADataset`) or one of drawn scenes
    (:class:`uavswarm.learning.world_datasets.WorldDataset`). Writes checkpoints (``model_<it>.pt``), the
    TorchScript policy (``policy.pt``), ``reward_curve.png`` and ``history.json`` to ``log_dir``
    when given. ``resume``: a checkpoint to continue from (skips behaviour cloning). Every file is
    written atomically; with ``logger="wandb"`` both phases log to one W&B run under ``log_dir``.

    ``eval_problem``: one-epoch problems (e.g. the test scenes) on which the policy's executed
    plans (:func:`executed_finals`) are scored after behaviour cloning and every
    ``eval_interval`` iterations: the learning curve (``TrainResult.eval_curve`` and
    ``history.json``'s ``eval``: iteration, environment steps, seconds, mean fitness, mean
    log10(1 + F), collision %). Scoring is outside the training's random streams: it changes no
    trained weight.

    In a world's closed loop (``env_cfg.mode == "timeslot"``) cloning learns from the data set's
    plans flown as the blend, one row per timeslot (observation at that timeslot, the blend's step
    as the action), and ``eval_problem`` is scored by the trajectories the policy flies
    (:func:`closed_loop`, :func:`uavswarm.problems.epoch.score_flown`)."""
    t0 = time.perf_counter()
    if isinstance(eval_interval, bool) or not isinstance(eval_interval, int) or eval_interval < 1:
        raise ValueError(f"eval_interval must be an int >= 1 (iterations between scores), got {eval_interval!r}")
    if env_cfg.mode == "timeslot" and env_cfg.world is None:
        raise ValueError(
            "train_ppo trains the closed loop (mode='timeslot') in a world (EnvConfig.world); the "
            "paper's environment trains epoch mode"
        )
    if env_cfg.world is not None and cfg.iterations_fixed > 0:
        raise ValueError(
            f"a world draws a new scene every episode: it has no fixed phase (iterations_fixed="
            f"{cfg.iterations_fixed}; pass 0)"
        )
    env = _phase_env(env_cfg, fixed=cfg.iterations_fixed > 0)
    runner = make_runner(env, cfg, log_dir)
    bc_losses: list[float] = []
    if resume is not None:
        if not os.path.exists(resume):
            raise FileNotFoundError(f"checkpoint to resume from not found: {resume!r}")
        runner.load(resume)
        runner.current_learning_iteration += 1  # the checkpoint's iteration is done: go on with the next one
        progress(f"resumed from {resume}: continuing at iteration {runner.current_learning_iteration}")
    elif bc_data is not None:
        targets = bc_targets
        obs, actions = targets(bc_data, env.core, max_rows=cfg.bc_rows, seed=cfg.seed)
        actor = runner.alg.actor
        bc_losses = behaviour_clone(
            actor,
            obs,
            actions,
            epochs=cfg.bc_epochs,
            lr=cfg.bc_lr,
            batch=cfg.bc_batch,
            seed=cfg.seed,
            min_steps=cfg.bc_min_steps,
            progress=lambda e, n, loss: progress(f"BC epoch {e}/{n}: MSE {loss:.5f}"),
        )
        check_warm_start(runner, obs, actions, bc_losses[-1])
        progress(f"behaviour cloning: MSE {bc_losses[0]:.4f} -> {bc_losses[-1]:.4f}; PPO starts from these weights")
    history = env.history
    curve: list[dict] = []
    steps_per_it = cfg.num_steps_per_env * env_cfg.num_envs

    def score(done_its: int) -> None:
        if eval_problem is None:
            return
        row = executed_score(runner.get_inference_policy(), eval_problem, env_cfg)
        runner.alg.train_mode()
        curve.append(
            {"iteration": done_its, "env_steps": done_its * steps_per_it, "seconds": time.perf_counter() - t0, **row}
        )
        progress(
            f"eval after {done_its} iterations: mean F {curve[-1]['fitness_mean']:.3e}, "
            f"collisions {curve[-1]['collision_pct']:.1f} %"
        )

    def learn(n: int, done: int) -> int:  # n iterations in chunks of eval_interval, scored after each
        while n > 0:
            k = min(n, eval_interval) if eval_problem is not None else n
            runner.learn(k)
            n, done = n - k, done + k
            score(done)
            if n > 0:  # the chunk ended on its last iteration: the next numbers on from the one after
                runner.current_learning_iteration += 1
        return done

    try:
        score(0)
        done = 0
        if cfg.iterations_fixed > 0:
            progress(f"PPO phase 1 (fixed start and jammer): {cfg.iterations_fixed} iterations")
            done = learn(cfg.iterations_fixed, done)
        if cfg.iterations_random > 0:
            env2 = _phase_env(env_cfg, fixed=False) if cfg.iterations_fixed > 0 else env
            env2.history = history
            runner.env = env2
            if cfg.iterations_fixed > 0:  # phase 1 ended on its last iteration: phase 2 numbers on from the next
                runner.current_learning_iteration += 1
            progress(f"PPO on random starts and jammers: {cfg.iterations_random} iterations")
            learn(cfg.iterations_random, done)
        ckpt = policy_path = curve_png = None
        if log_dir is not None:
            os.makedirs(log_dir, exist_ok=True)
            ckpt = os.path.join(log_dir, "model_final.pt")
            runner.save(ckpt)
            policy_path = export_policy(runner, os.path.join(log_dir, "policy.pt"))
            atomic_json(
                os.path.join(log_dir, "history.json"),
                {
                    "history": history,
                    "bc_losses": bc_losses,
                    "steps_per_iteration": cfg.num_steps_per_env,
                    "env": env_cfg.to_dict(),
                    "ppo": dataclasses.asdict(cfg),
                    "eval": curve,
                },
                indent=None,
            )
            curve_png = plots.reward_curve(
                history,
                os.path.join(log_dir, "reward_curve.png"),
                cfg.num_steps_per_env,
                phase_split=cfg.iterations_fixed,
            )
    finally:
        if cfg.logger == "wandb":
            RunWandbWriter.finish()
    return TrainResult(
        runner, history, bc_losses, ckpt, policy_path, curve_png, time.perf_counter() - t0, eval_curve=curve
    )


def _act(policy, obs: dict, b: int) -> torch.Tensor:
    with torch.no_grad():
        if isinstance(policy, torch.jit.ScriptModule):
            return policy(obs["policy"])
        return policy(TensorDict(obs, batch_size=[b]))


def _problem_core(env_cfg: EnvConfig, problem: EpochProblem, **kw) -> SwarmEnvCore:
    """A core of the policy's world (``env_cfg``, ``kw`` replaced) with one environment per
    problem, under the problems' rule and models; problems of another world are refused."""
    cfg = dataclasses.replace(
        env_cfg,
        num_envs=problem.n_scenarios,
        rule=problem.rule,
        radio=problem.radio,
        links=problem.links,
        continuous_rule3=problem.continuous_rule3,
        **kw,
    )
    core = SwarmEnvCore(cfg)
    if problem.geometry != core.geometry or problem.n_uavs != core.n or problem.n_jammers != core.world.n_jammers:
        raise ValueError(
            f"the policy's world ({core.world.describe()}, {core.geometry}) is not the problems' "
            f"({problem.n_uavs} UAVs, {problem.n_jammers} jammer(s), {problem.geometry})"
        )
    return core


def _world_policy_finals(policy, problem: EpochProblem, env_cfg: EnvConfig) -> tuple[torch.Tensor, float]:
    s = problem.n_scenarios
    core = _problem_core(env_cfg, problem)
    t0 = time.perf_counter()
    path = None if problem.jammer_path is None else problem.jammer_path.float()
    obs = core.observe_scenes(problem.starts.float(), problem.jammers().float(), path)
    finals = problem.within_reach(core.finals_from_action(_act(policy, obs, s)))
    return finals, (time.perf_counter() - t0) / max(1, s)


def closed_loop(policy, problem: EpochProblem, env_cfg: EnvConfig) -> tuple[torch.Tensor, torch.Tensor | None, float]:
    """Fly one-epoch problems of a world in the closed loop: the policy steps every scene's swarm
    timeslot by timeslot exactly as the environment (``env_cfg``, ``mode="timeslot"``) steps it,
    from the problem's starts, with the jammers where the problem has them (their path; a reactive
    jammer follows the swarm as flown). Returns (trajectories [S, T, N, D], the flown nulls
    [S, T, N] with ``control_nulls``, else None: at each UAV's strongest jammer, seconds per decision:
    a scene's whole epoch of T - 1 steps)."""
    if env_cfg.mode != "timeslot" or env_cfg.world is None:
        raise ValueError("closed_loop flies a world's closed loop: EnvConfig(mode='timeslot', world=...)")
    s = problem.n_scenarios
    core = _problem_core(env_cfg, problem, epochs_per_episode=1, device="cpu")
    starts, jam, path = problem.starts.float(), problem.jammers().float(), None
    if core.jammer_path is not None:  # every motion but a reactive one: the problem's path over the epoch
        slots = core.jammer_path.shape[1]
        path = (
            problem.jammer_path
            if problem.jammer_path is not None
            else core.motion.path(problem.jammers(), slots, core.geometry.timeslot_s)
        )
        path = path.float()[:, :slots]
    core.set_scenes(starts, jam, path)
    traj, nulls = [starts], [core.nulls.clone()]
    t0 = time.perf_counter()
    for _ in range(core.max_episode_length):
        core.step(_act(policy, core.observations(), s))
        traj.append(core.pos.clone())
        nulls.append(core.nulls.clone())
    seconds = (time.perf_counter() - t0) / max(1, s)
    return torch.stack(traj, 1), (torch.stack(nulls, 1) if core.cfg.control_nulls else None), seconds


def export_policy(runner: OnPolicyRunner, path: str) -> str:
    """The TorchScript inference policy (rsl-rl's ``as_jit``), written atomically."""
    jit_model = runner.alg.get_policy().as_jit()
    jit_model.to("cpu")
    scripted = torch.jit.script(jit_model)
    return atomic_write(path, lambda f: torch.jit.save(scripted, f), suffix=".pt")


def load_policy(path: str):
    """A TorchScript policy exported by :func:`train_ppo` (``policy.pt``); a missing or
    unreadable file raises an error that names it."""
    return read_artifact(path, "PPO policy", lambda p: torch.jit.load(p, map_location="cpu"))


def policy_finals(policy, problem: EpochProblem, env_cfg: EnvConfig | None = None) -> tuple[torch.Tensor, float]:
    """Plan the finals of one-epoch problems with a policy (TorchScript module or rsl-rl model
    taking the ``policy`` observation group). Returns (finals [S, N, 2], seconds per decision).
    With a world's ``env_cfg`` (``EnvConfig.world``) the problems are that world's (N UAVs, J
    moving jammers, 3-D: finals [S, N, D]); the environment observes them as it does in training."""
    if env_cfg is not None and env_cfg.world is not None:
        return _world_policy_finals(policy, problem, env_cfg)
    cfg = dataclasses.replace(
        env_cfg or EnvConfig(),
        num_envs=1,
        rule=problem.rule,
        random_starts=False,
        random_jammer=False,
        radio=problem.radio,
        geometry=problem.geometry,
        links=problem.links,
        continuous_rule3=problem.continuous_rule3,
    )
    core = SwarmEnvCore(cfg)
    if not problem.paper_jammer:
        raise ValueError(
            f"the policy's environment has one static jammer; the problems have {problem.n_jammers} "
            f"jammer(s) ({getattr(problem.jammer_motion, 'name', 'static')})"
        )
    starts = problem.starts.float()
    t0 = time.perf_counter()
    finals = problem.within_reach(
        core.finals_from_action(_act(policy, core.observe_scenes(starts, problem.jammer.float()), starts.shape[0]))
    )
    return finals, (time.perf_counter() - t0) / max(1, starts.shape[0])


def executed_finals(policy, problem: EpochProblem, env_cfg: EnvConfig | None = None) -> tuple[torch.Tensor, float]:
    """The plans a policy executes: :func:`policy_finals`, then, when the policy trained inside the
    safety layer (``env_cfg.safety_layer``, rules 2-3), through it (:func:`uavswarm.problems.epoch.repair_plan`,
    as the environment applies it); seconds per decision include the repair."""
    t0 = time.perf_counter()
    finals, _ = policy_finals(policy, problem, env_cfg)
    if env_cfg is not None and env_cfg.safety_layer and problem.rule > 1:
        finals = repair_plan(problem, finals.to(problem.starts.dtype))
    return finals, (time.perf_counter() - t0) / max(1, problem.n_scenarios)


def executed_score(policy, problem: EpochProblem, env_cfg: EnvConfig | None = None) -> dict:
    """The summary of a policy's executed plans (:func:`executed_finals`; in the closed loop,
    ``env_cfg.mode == "timeslot"``, the trajectories :func:`closed_loop` flies, a missed target cell
    counted with the collisions) on the problems: mean fitness, mean log10(1 + F), collision %."""
    if env_cfg is not None and env_cfg.mode == "timeslot":  # the closed loop: the trajectories flown
        traj, nulls, _ = closed_loop(policy, problem, env_cfg)
        sc = score_flown(problem, traj.to(problem.starts.dtype), nulls=nulls)
    else:
        sc = score_finals(problem, executed_finals(policy, problem, env_cfg)[0].to(problem.starts.dtype))
    f = sc.fitness.double()
    return {
        "fitness_mean": float(f.mean()),
        "log10_fitness_mean": float(torch.log10(1.0 + f).mean()),
        "collision_pct": float((~sc.feasible).double().mean() * 100.0),
    }
