"""uavswarm.learning.rl.train: :func:`train_ppo`: behaviour cloning, then PPO on drawn scenes (after
the paper's optional phase 1 on a fixed start and jammer), with checkpoints, resume, the TorchScript
export, logs, a reward-curve figure and, given test problems, the learning curve of the executed plans."""

from __future__ import annotations

import dataclasses
import os
import time
from dataclasses import dataclass, field

from rsl_rl.runners import OnPolicyRunner

from uavswarm._io import atomic_json
from uavswarm.learning.env import EnvConfig, RslRlAgentsVecEnv, RslRlVecEnv
from uavswarm.learning.rl.cloning import bc_targets, behaviour_clone, check_warm_start
from uavswarm.learning.rl.policy import executed_score, export_policy
from uavswarm.learning.rl.runner import PPOConfig, RunWandbWriter, make_runner
from uavswarm.problems import plots
from uavswarm.problems.epoch import EpochProblem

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
    cls = RslRlAgentsVecEnv if env_cfg.mode == "agents" else RslRlVecEnv
    return cls(dataclasses.replace(env_cfg, random_starts=not fixed, random_jammer=not fixed))


#: what the critic reads (rsl-rl's ``obs_groups``): the centralised tasks' critic group; every UAV an
#: agent, MAPPO's critic the agent's observation and the global state, IPPO's the observation alone
CRITICS = {"central": ("critic",), "mappo": ("policy", "state"), "ippo": ("policy",)}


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
    critic: str | None = None,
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
    (:func:`closed_loop`, :func:`uavswarm.problems.epoch.score_flown`).

    Every UAV an agent (``env_cfg.mode == "agents"``): the agents are the rows of rsl-rl's
    ``VecEnv`` (:class:`uavswarm.learning.env.RslRlAgentsVecEnv`), one actor shared by all of them;
    ``critic`` (:data:`CRITICS`) is "mappo" (the default: the agent's observation and the global
    state) or "ippo" (its observation alone); cloning learns per agent from the plans flown as the
    blend, and ``eval_problem`` is scored by the closed loop the agents fly."""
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
    agents = env_cfg.mode == "agents"
    critic = critic or ("mappo" if agents else "central")
    if critic not in CRITICS or agents != (critic != "central"):
        raise ValueError(
            f"critic={critic!r}: the per-agent task takes 'mappo' or 'ippo', the centralised tasks 'central' "
            f"(env mode {env_cfg.mode!r})"
        )
    if agents and env_cfg.world is None:
        raise ValueError("train_ppo trains the agents (mode='agents') in a world (EnvConfig.world)")
    env = _phase_env(env_cfg, fixed=cfg.iterations_fixed > 0)
    runner = make_runner(env, cfg, log_dir, CRITICS[critic])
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
