"""uavswarm.physics.radio.metrics: what the kernel returns (:class:`LinkMetrics`, :class:`EpochMetrics`)."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from uavswarm.physics.radio.budget import pairs
from uavswarm.physics.radio.kernels import rows_to_matrix


class LinkMetrics:
    """Result of :func:`link_metrics`; every field has the broadcast batch shape ``[...]`` first.

    ``c_avg``, ``c_min``, ``fitness`` [...]: tensors. ``capacity`` [..., N, N] bit/s
    (``capacity[..., i, j]`` is link i -> j, zero on the diagonal), ``used`` [..., N, N] bool
    (the links counted in C_avg and C_min) and ``interference_dbm`` [..., N] (the jammer power
    each UAV receives, after the released truncation when that quirk is on) are assembled on
    first access, so a caller that only needs the fitness (the GA) never pays for them.
    """

    def __init__(self, cap_rows, used_rows, interf, c_avg, c_min, fitness, batch: torch.Size, n: int):
        self._cap_rows, self._used_rows, self._interf = cap_rows, used_rows, interf
        self._batch, self._n = tuple(batch), n
        self.c_avg, self.c_min, self.fitness = c_avg, c_min, fitness
        self._cache: dict[str, torch.Tensor] = {}

    def _matrix(self, key: str, rows: torch.Tensor) -> torch.Tensor:
        if rows is None:
            raise ValueError("this LinkMetrics was computed with keep_links=False: only c_avg, c_min and fitness exist")
        if key not in self._cache:
            full = rows_to_matrix(rows, self._n)  # [N, N, B]
            self._cache[key] = full.permute(2, 0, 1).reshape(*self._batch, self._n, self._n)
        return self._cache[key]

    @property
    def capacity(self) -> torch.Tensor:
        return self._matrix("capacity", self._cap_rows)

    @property
    def capacity_links(self) -> torch.Tensor:
        """Capacities of the N(N-1) directed links [..., N(N-1)], in row-major order of the
        matrix without its diagonal ((0,1), (0,2), ..., (1,0), (1,2), ...): the same values as
        ``capacity[..., ~eye]``, gathered straight from the kernel's rows (no N x N matrix)."""
        if self._cap_rows is None:
            raise ValueError("this LinkMetrics was computed with keep_links=False: only c_avg, c_min and fitness exist")
        if "links" not in self._cache:
            rows = self._cap_rows.index_select(0, pairs(self._n, self._cap_rows.device).offdiag_rows)
            self._cache["links"] = rows.t().reshape(*self._batch, rows.shape[0])
        return self._cache["links"]

    @property
    def used(self) -> torch.Tensor:
        return self._matrix("used", self._used_rows) > 0.5

    @property
    def interference_dbm(self) -> torch.Tensor:
        if self._interf is None:
            raise ValueError("this LinkMetrics was computed with keep_links=False: only c_avg, c_min and fitness exist")
        return self._interf.permute(1, 0).reshape(*self._batch, self._n)

    def __repr__(self) -> str:
        return f"LinkMetrics(batch={self._batch}, n_uavs={self._n}, fitness={self.fitness!r})"


@dataclass
class EpochMetrics:
    """Result of :func:`epoch_fitness`: means over the T timeslots, and F per timeslot."""

    fitness: torch.Tensor  # [...]
    c_avg: torch.Tensor  # [...]
    c_min: torch.Tensor  # [...]
    fitness_t: torch.Tensor  # [..., T]
