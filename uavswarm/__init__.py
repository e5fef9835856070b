"""uavswarm: anti-jamming UAV swarms with null-steering antennas, in PyTorch.

The library is importable without Hydra. Main modules:

- :mod:`uavswarm.radio`: the batched radio kernel (``RadioConfig``, ``link_metrics``, ``epoch_fitness``);
- :mod:`uavswarm.antenna`: swappable antenna patterns;
- :mod:`uavswarm.geometry`: cells, grids, timeslot interpolation, rotation, collision rules.
"""

from . import antenna, geometry, radio
from .radio import EpochMetrics, LinkMetrics, RadioConfig, epoch_fitness, link_metrics, nulls_toward

__version__ = "0.1.0"


def _register_gymnasium() -> None:
    """Register ``UAVSwarm-v0`` so ``gymnasium.make_vec("UAVSwarm-v0", num_envs=N)`` works."""
    from gymnasium.envs.registration import register, registry

    if "UAVSwarm-v0" not in registry:
        register(id="UAVSwarm-v0", vector_entry_point="uavswarm.env:make_gym_vector_env")


_register_gymnasium()

__all__ = [
    "antenna",
    "geometry",
    "radio",
    "RadioConfig",
    "LinkMetrics",
    "EpochMetrics",
    "link_metrics",
    "epoch_fitness",
    "nulls_toward",
]
