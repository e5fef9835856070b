"""uavswarm: anti-jamming UAV swarms with null-steering antennas, in PyTorch.

The library is importable without Hydra. Its layers, each importing only the ones before it:

- :mod:`uavswarm.physics`: the radio kernel, antennas, jammers, geometry;
- :mod:`uavswarm.problems`: the epoch problem and its scorer, test inputs, worlds, metrics;
- :mod:`uavswarm.planners`: GA, CMA-ES, gradient, exhaustive search, the paper's scenarios;
- :mod:`uavswarm.learning`: data sets, supervised learners, the environment, PPO;
- :mod:`uavswarm.workflows`: what ``train.py`` and ``evaluate.py`` do.

The names below are the kernel's front door: ``from uavswarm import RadioConfig, link_metrics``.
"""

from uavswarm import threads
from uavswarm.physics.radio import EpochMetrics, LinkMetrics, RadioConfig, epoch_fitness, link_metrics, nulls_toward
from uavswarm.threads import set_threads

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
]
