"""uavswarm.physics.radio: the one batched radio kernel that every algorithm scores with.

``link_metrics(positions, nulls_deg, jammer, cfg)`` takes UAV positions ``[..., N, 2]`` (m),
antenna null directions ``[..., N]`` (degrees) and the jammer ``[..., 2]`` (or ``[..., J, 2]``
with ``multi_jammer=True``); the leading dimensions broadcast against each other. It returns
per-link Shannon capacities ``[..., N, N]``, the mask of counted links, C_avg, C_min and the
fitness F = C_avg^alpha * C_min^beta, exactly as ``shared/MODEL.md`` section 1 specifies.

Internally the batch is flattened and moved to the last, contiguous axis (``[N, N, B]``) and
processed in chunks that stay in cache; that layout is what makes the elementwise work
vectorise (see ``benchmarks/kernel.py``). Nothing loops over samples, links or scenarios.

The package's modules, each with one job: :mod:`~uavswarm.physics.radio.config` (the model and
its presets), :mod:`~uavswarm.physics.radio.inputs` (input checks, batch-last layout),
:mod:`~uavswarm.physics.radio.budget` (the link budget's building blocks),
:mod:`~uavswarm.physics.radio.kernels` (the unrolled, tensorized and array kernels),
:mod:`~uavswarm.physics.radio.compile` (``torch.compile``), :mod:`~uavswarm.physics.radio.metrics`
(the results) and :mod:`~uavswarm.physics.radio.links` (the functions below).
"""

from uavswarm.physics.radio.budget import Budget, capacity, count_links, jammer_at, pair_list, pair_signal
from uavswarm.physics.radio.compile import compile_enabled, set_compile
from uavswarm.physics.radio.config import LINK_MODES, NULL_POLICIES, RadioConfig
from uavswarm.physics.radio.inputs import COORDINATE_RESOLUTION_M, check_coordinates
from uavswarm.physics.radio.kernels import fitness_of
from uavswarm.physics.radio.links import draw_shadowing, epoch_fitness, link_metrics, nulls_at_strongest, nulls_toward
from uavswarm.physics.radio.metrics import EpochMetrics, LinkMetrics

__all__ = [
    "RadioConfig",
    "LinkMetrics",
    "EpochMetrics",
    "link_metrics",
    "epoch_fitness",
    "nulls_toward",
    "draw_shadowing",
    "LINK_MODES",
    "NULL_POLICIES",
    "nulls_at_strongest",
    "set_compile",
    "compile_enabled",
    "check_coordinates",
    "COORDINATE_RESOLUTION_M",
    # the link budget's building blocks (shared with uavswarm.planners.exhaustive)
    "Budget",
    "capacity",
    "count_links",
    "fitness_of",
    "jammer_at",
    "pair_list",
    "pair_signal",
]
