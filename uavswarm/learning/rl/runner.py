"""uavswarm.learning.rl.runner: PPO's settings (:class:`PPOConfig`) and rsl-rl's runner over the
environment (:func:`train_cfg`, :func:`make_runner`), with a W&B writer that keeps one run per training."""

from __future__ import annotations

import os
import types
from dataclasses import dataclass

import torch
from rsl_rl.runners import OnPolicyRunner
from rsl_rl.utils.wandb_log_writer import WandbLogWriter

from uavswarm._checks import require_ints
from uavswarm._io import atomic_torch_save
from uavswarm.learning.env import RslRlVecEnv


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


def train_cfg(cfg: PPOConfig, critic_groups: tuple[str, ...] = ("critic",)) -> dict:
    """rsl-rl's runner configuration (a plain dict); ``critic_groups``: the observation groups the
    critic reads (the centralised tasks' ``critic``; the agents' ``policy`` and ``state`` for MAPPO,
    ``policy`` alone for IPPO)."""
    logger = {
        "tensorboard": "tensorboard",
        "none": "tensorboard",
        "wandb": {"class_name": "uavswarm.learning.rl.runner:RunWandbWriter", "project_name": cfg.wandb_project},
    }[cfg.logger]
    return {
        "num_steps_per_env": cfg.num_steps_per_env,
        "save_interval": cfg.save_interval,
        "obs_groups": {"actor": ["policy"], "critic": list(critic_groups)},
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


def make_runner(
    env: RslRlVecEnv, cfg: PPOConfig, log_dir: str | None = None, critic_groups: tuple[str, ...] = ("critic",)
) -> OnPolicyRunner:
    torch.manual_seed(cfg.seed)
    runner = OnPolicyRunner(
        env, train_cfg(cfg, critic_groups), log_dir=None if cfg.logger == "none" else log_dir, device=str(env.device)
    )
    runner.save = types.MethodType(save_checkpoint, runner)  # rsl-rl's periodic checkpoints, written atomically
    return runner


def save_checkpoint(runner: OnPolicyRunner, path: str, infos: dict | None = None) -> None:
    """``OnPolicyRunner.save`` with the checkpoint written to a temporary file and renamed."""
    saved = runner.alg.save()
    saved["iter"], saved["infos"] = runner.current_learning_iteration, infos
    atomic_torch_save(path, saved)
    runner.logger.save_model(path, runner.current_learning_iteration)
