"""uavswarm.physics.geometry: cells and grids, timeslot interpolation, the speed limit, rotation of a
scene (Adaptive Movement Model), the three collision rules and the repair (MODEL.md sections 2-3).

All functions are batched torch functions: any leading dimensions, CPU or CUDA.
Trajectories are ``[..., T, N, 2]`` (timeslot, UAV, xy) in metres (``[..., T, N, 3]`` in 3-D).
Modules: :mod:`~uavswarm.physics.geometry.cells`, :mod:`~uavswarm.physics.geometry.motion`,
:mod:`~uavswarm.physics.geometry.frame`, :mod:`~uavswarm.physics.geometry.collisions`,
:mod:`~uavswarm.physics.geometry.repair`.
"""

from uavswarm.physics.geometry.cells import (
    DEFAULT_MIN_SEPARATION_M,
    RULES,
    START_SAMPLERS,
    Cell,
    GeometryConfig,
    sample_separated_box,
    sample_sequential_box,
)
from uavswarm.physics.geometry.collisions import (
    CollisionReport,
    check_collisions,
    check_rule,
    closest_approach,
    pairwise_distances,
)
from uavswarm.physics.geometry.frame import AdaptiveFrame, rotate
from uavswarm.physics.geometry.motion import (
    CELL_TOL_M,
    SPEED_RTOL,
    interpolate,
    keep_formation,
    limit_steps,
    speed_excess,
    speed_violations,
    step_lengths,
    within_reach,
)
from uavswarm.physics.geometry.repair import REPAIR_VERSION, repair_finals

__all__ = [
    "CELL_TOL_M",
    "DEFAULT_MIN_SEPARATION_M",
    "REPAIR_VERSION",
    "Cell",
    "GeometryConfig",
    "sample_separated_box",
    "sample_sequential_box",
    "START_SAMPLERS",
    "RULES",
    "interpolate",
    "step_lengths",
    "speed_violations",
    "speed_excess",
    "within_reach",
    "SPEED_RTOL",
    "limit_steps",
    "keep_formation",
    "repair_finals",
    "rotate",
    "AdaptiveFrame",
    "pairwise_distances",
    "closest_approach",
    "CollisionReport",
    "check_collisions",
    "check_rule",
]
