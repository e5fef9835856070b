"""uavswarm: anti-jamming UAV swarms with null-steering antennas, in PyTorch.

The library is importable without Hydra. Its layers, each importing only the ones before it:

- :mod:`uavswarm.physics`: the radio kernel, antennas, jammers, geometry;
- :mod:`uavswarm.problems`: the epoch problem and its scorer, test inputs, worlds, metrics;
- :mod:`uavswarm.planners`: GA, CMA-ES, gradient, exhaustive search, the paper's scenarios;
- :mod:`uavswarm.learning`: data sets, supervised learners, the environment, PPO;
- :mod:`uavswarm.workflows`: what ``train.py`` and ``evaluate.py`` do.

The names below are the kernel's front door: ``from uavswarm import RadioConfig, link_metrics``, and
the field's RL libraries' way in (:mod:`uavswarm.workflows.envs`): ``uavswarm.parallel_env`` (PettingZoo),
``uavswarm.torchrl_env`` (TorchRL) and ``uavswarm.sb3_vec_env`` (stable-baselines3), each importing its
library only when called.
"""

from uavswarm import threads
from uavswarm.physics.radio import EpochMetrics, LinkMetrics, RadioConfig, epoch_fitness, link_metrics, nulls_toward
from uavswarm.threads import set_threads


def parallel_env(scenario="swarm8_patrol", rule: int = 3, **overrides):
    """A PettingZoo ``ParallelEnv`` of the per-agent task (:func:`uavswarm.workflows.envs.parallel_env`)."""
    from uavswarm.workflows.envs import parallel_env as make

    return make(scenario, rule, **overrides)


def torchrl_env(scenario="swarm8_patrol", rule: int = 2, num_envs: int = 64, **overrides):
    """A TorchRL ``EnvBase`` of the per-agent task (:func:`uavswarm.workflows.envs.torchrl_env`)."""
    from uavswarm.workflows.envs import torchrl_env as make

    return make(scenario, rule, num_envs, **overrides)


def sb3_vec_env(num_envs: int = 64, scenario="paper", rule: int = 2, mode: str = "epoch", **overrides):
    """A stable-baselines3 ``VecEnv`` of the centralised task (:func:`uavswarm.workflows.envs.sb3_vec_env`)."""
    from uavswarm.workflows.envs import sb3_vec_env as make

    return make(num_envs, scenario, rule, mode, **overrides)


__version__ = "0.1.0"


def _register_gymnasium() -> None:
    """Register ``UAVSwarm-v0`` so ``gymnasium.make_vec("UAVSwarm-v0", num_envs=N)`` works."""
    from gymnasium.envs.registration import register, registry

    if "UAVSwarm-v0" not in registry:
        register(
            id="UAVSwarm-v0",
            entry_point="uavswarm.learning.env:SwarmGymEnv",
            vector_entry_point="uavswarm.learning.env:make_gym_vector_env",
        )


_register_gymnasium()

__all__ = [
    "threads",
    "set_threads",
    "RadioConfig",
    "LinkMetrics",
    "EpochMetrics",
    "link_metrics",
    "epoch_fitness",
    "nulls_toward",
    "parallel_env",
    "torchrl_env",
    "sb3_vec_env",
]
