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

from uavswarm.learning.rl.cloning import (
    BC_ALL_ORDERINGS_UP_TO,
    bc_schedule,
    bc_targets,
    behaviour_clone,
    check_warm_start,
)
from uavswarm.learning.rl.policy import (
    closed_loop,
    executed_finals,
    executed_score,
    export_policy,
    load_policy,
    policy_finals,
)
from uavswarm.learning.rl.runner import PPOConfig, make_runner, train_cfg
from uavswarm.learning.rl.train import TrainResult, train_ppo

__all__ = [
    "PPOConfig",
    "train_cfg",
    "make_runner",
    "bc_targets",
    "bc_schedule",
    "behaviour_clone",
    "check_warm_start",
    "BC_ALL_ORDERINGS_UP_TO",
    "train_ppo",
    "TrainResult",
    "policy_finals",
    "executed_finals",
    "executed_score",
    "closed_loop",
    "export_policy",
    "load_policy",
]
