"""uavswarm: anti-jamming UAV swarms with null-steering antennas, in PyTorch.

The library is importable without Hydra. Main modules:

- :mod:`uavswarm.radio`: the batched radio kernel (``RadioConfig``, ``link_metrics``, ``epoch_fitness``);
- :mod:`uavswarm.antenna`: swappable antenna patterns;
- :mod:`uavswarm.geometry`: cells, grids, timeslot interpolation, rotation, collision rules.
"""

from . import antenna, geometry, radio, threads
from .radio import EpochMetrics, LinkMetrics, RadioConfig, epoch_fitness, link_metrics, nulls_toward
from .threads import set_threads

__version__ = "0.1.0"


def _register_gymnasium() -> None:
    """Register ``UAVSwarm-v0`` so ``gymnasium.make_vec("UAVSwarm-v0", num_envs=N)`` works."""
    from gymnasium.envs.registration import register, registry

    if "UAVSwarm-v0" not in registry:
        register(id="UAVSwarm-v0", entry_point="uavswarm.env:SwarmGymEnv",
                 vector_entry_point="uavswarm.env:make_gym_vector_env")


_register_gymnasium()

__all__ = [
    "antenna",
    "geometry",
    "radio",
    "threads",
    "set_threads",
    "RadioConfig",
    "LinkMetrics",
    "EpochMetrics",
    "link_metrics",
    "epoch_fitness",
    "nulls_toward",
]
