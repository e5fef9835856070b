"""uavswarm.problems.inputs: the scenes the paper's problems start from (MODEL.md sections 2 and 5).

The authors' test inputs (:func:`load_paper_test_inputs`, :func:`default_test_inputs_path`), the
discrete grids of starts and jammers the discrete data set enumerates (:func:`discrete_runs`), the
continuous test inputs and the disc sampler of the Adaptive Movement Model, and the four fixed
formations of the static-antenna scenario (:data:`FORMATIONS`).
"""

from __future__ import annotations

import itertools
import math
import os

import torch

from uavswarm.physics.geometry import GeometryConfig

__all__ = [
    "default_test_inputs_path",
    "discrete_start_sets",
    "discrete_jammers",
    "discrete_runs",
    "load_paper_test_inputs",
    "test_input_columns",
    "continuous_test_inputs",
    "FORMATIONS",
    "sample_disc",
]


def default_test_inputs_path() -> str:
    """The authors' 100 test inputs: ``assets/paper_test_inputs.csv``, a verbatim copy of
    ``shared/data/paper_test_inputs.csv`` shipped with the package so that evaluation does not
    depend on where the checkout sits (override: UAVSWARM_TEST_INPUTS)."""
    env = os.environ.get("UAVSWARM_TEST_INPUTS")
    if env:
        return env
    here = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    return os.path.join(here, "assets", "paper_test_inputs.csv")


def discrete_start_sets(geometry: GeometryConfig | None = None, n_uavs: int = 4, dtype=torch.float32) -> torch.Tensor:
    """All n-subsets of the start grid ({0,20,40,60}^2), in lexicographic order: [C(16, n), n, 2]."""
    geometry = geometry or GeometryConfig()
    grid = geometry.start_cell.grid(geometry.grid_n, dtype=dtype)
    combos = torch.tensor(list(itertools.combinations(range(grid.shape[0]), n_uavs)), dtype=torch.long)
    return grid[combos]


def discrete_jammers(geometry: GeometryConfig | None = None, step_m: float = 20.0, dtype=torch.float32) -> torch.Tensor:
    """Jammer x in {0, 20, ..., 120} at y = 500: [7, 2]."""
    geometry = geometry or GeometryConfig()
    lo, hi = geometry.jammer_x_range_m
    n = int(round((hi - lo) / step_m)) + 1
    xs = torch.linspace(lo, hi, n, dtype=dtype)
    return torch.stack([xs, torch.full_like(xs, geometry.jammer_y_m)], dim=-1)


def discrete_runs(geometry: GeometryConfig | None = None, n_uavs: int = 4, dtype=torch.float32):
    """The discrete training set's GA runs: (starts [R, N, 2], jammer [R, 2]), R = 1,820 x 7 = 12,740.

    Ordered jammer-major: run r has jammer r // 1820 and start set r % 1820.
    """
    starts = discrete_start_sets(geometry, n_uavs, dtype)
    jams = discrete_jammers(geometry, dtype=dtype)
    r_starts = starts.repeat(jams.shape[0], 1, 1)
    r_jams = jams.repeat_interleave(starts.shape[0], dim=0)
    return r_starts, r_jams


def test_input_columns(n_uavs: int) -> list[str]:
    """The header of a test-input csv: jammer_x, jammer_y, start_x1, start_y1, ..., start_yN."""
    return ["jammer_x", "jammer_y"] + [f"start_{c}{i}" for i in range(1, n_uavs + 1) for c in "xy"]


def load_paper_test_inputs(path: str, dtype=torch.float32, geometry: GeometryConfig | None = None):
    """Continuous test inputs from a csv with the header ``jammer_x,jammer_y,start_x1,start_y1,
    ...`` (the authors' 100 inputs by default): (starts [R, N, 2], jammer [R, 2]). A missing or
    misnamed header, a row of another length, a value that is not a finite number or, with
    ``geometry``, a start outside its start cell raises, naming the file, the line and what was
    expected. A UTF-8 byte-order mark before the header is read as such."""
    import csv

    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            rows = list(csv.reader(f))
    except OSError as exc:
        raise FileNotFoundError(f"test inputs not found at {path!r}") from exc
    if not rows:
        raise ValueError(f"{path!r}: empty file; expected a header {test_input_columns(4)} and one row per input")
    header = [h.strip() for h in rows[0]]
    n = (len(header) - 2) // 2
    if len(header) < 6 or len(header) % 2 or header != test_input_columns(n):
        raise ValueError(
            f"{path!r}: line 1 must be the header {','.join(test_input_columns(max(n, 2)))}; got {','.join(header)!r}"
        )
    values, lines = [], []
    for k, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != len(header):
            raise ValueError(f"{path!r} line {k}: expected {len(header)} values ({','.join(header)}), got {len(row)}")
        try:
            vals = [float(c) for c in row]
        except ValueError:
            raise ValueError(f"{path!r} line {k}: expected numbers, got {row!r}") from None
        if not all(math.isfinite(v) for v in vals):
            raise ValueError(f"{path!r} line {k}: values must be finite, got {row!r}")
        values.append(vals)
        lines.append(k)
    if not values:
        raise ValueError(f"{path!r}: no test inputs below the header")
    t = torch.tensor(values, dtype=torch.float64)
    starts = t[:, 2:].reshape(t.shape[0], -1, 2)
    if geometry is not None:
        c = geometry.start_cell
        outside = ~c.contains(starts, atol=1e-6)  # [R, N]
        if bool(outside.any()):
            r, i = (int(v) for v in outside.nonzero()[0])
            x, y = starts[r, i].tolist()
            raise ValueError(
                f"{path!r} line {lines[r]}: start {i + 1} ({x:g}, {y:g}) is outside the start cell "
                f"[{c.x_min:g}, {c.x_max:g}] x [{c.y_min:g}, {c.y_max:g}] m; every start must be in it"
            )
    t = t.to(dtype)
    return t[:, 2:].reshape(t.shape[0], -1, 2), t[:, :2]


def continuous_test_inputs(
    n_formations: int = 10,
    n_jammers: int = 10,
    n_uavs: int = 4,
    *,
    generator=None,
    geometry: GeometryConfig | None = None,
    min_separation: float = 20.0,
    dtype=torch.float32,
):
    """Fresh continuous test inputs: formations uniform in the start cell with every pair at least
    ``min_separation`` apart (rejection sampling, as the authors' inputs: their closest pair is
    21.4 m) x jammer x evenly spaced over [0, 120] at y = 500, jammer-major:
    (starts [F*J, N, 2], jammer [F*J, 2])."""
    geometry = geometry or GeometryConfig()
    forms = geometry.start_cell.sample_separated(n_formations, n_uavs, min_separation, generator=generator, dtype=dtype)
    lo, hi = geometry.jammer_x_range_m
    xs = torch.linspace(lo, hi, n_jammers, dtype=dtype)
    jams = torch.stack([xs, torch.full_like(xs, geometry.jammer_y_m)], -1)
    return forms.repeat(n_jammers, 1, 1), jams.repeat_interleave(n_formations, dim=0)


def sample_disc(
    n: int, n_uavs: int = 4, center=(30.0, 30.0), radius: float = 30.0, *, generator=None, dtype=torch.float32
):
    """Uniform points in a disc (Adaptive Movement Model starts): [n, n_uavs, 2]."""
    r = radius * torch.sqrt(torch.rand(n, n_uavs, generator=generator, dtype=dtype))
    a = 2 * math.pi * torch.rand(n, n_uavs, generator=generator, dtype=dtype)
    c = torch.tensor(center, dtype=dtype)
    return c + torch.stack([r * torch.cos(a), r * torch.sin(a)], -1)


#: Four fixed formations for the static-antenna scenario (metres, in the start cell). The
#: released notebook's formations A-D are not in shared/, so these are ours: a line, a square,
#: a diamond and a tight cluster, chosen to span sparse to dense geometries.
FORMATIONS: dict[str, tuple[tuple[float, float], ...]] = {
    "A_line": ((0.0, 30.0), (20.0, 30.0), (40.0, 30.0), (60.0, 30.0)),
    "B_square": ((0.0, 0.0), (60.0, 0.0), (0.0, 60.0), (60.0, 60.0)),
    "C_diamond": ((30.0, 0.0), (60.0, 30.0), (30.0, 60.0), (0.0, 30.0)),
    "D_cluster": ((20.0, 20.0), (40.0, 20.0), (20.0, 40.0), (40.0, 40.0)),
}
