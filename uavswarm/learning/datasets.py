"""uavswarm.learning.datasets: the GA data sets that train the learners (MODEL.md section 5).

- ``discrete``: one GA run per (4-subset of the start grid {0,20,40,60}^2, jammer x in
  {0, 20, ..., 120} at y = 500): 1,820 x 7 = 12,740 runs per rule, finals on the target grid;
- ``continuous``: one GA run per continuous test input (by default the authors' 100 inputs in
  ``shared/data/paper_test_inputs.csv``, shipped as ``assets/paper_test_inputs.csv``), continuous finals.

Each run is stored with all N! orderings of the UAV indices (24 for N = 4): 305,760 rows per
rule for the discrete set, 2,400 for the continuous one. Row layout: features
``[jammer_x, jammer_y, start_x1, start_y1, ..., start_xN, start_yN]`` and targets
``[final_x1, final_y1, ..., final_xN, final_yN]``, plus the GA's fitness / C_avg / C_min (means
over the 6 timeslots), feasibility, run and ordering indices.

Generation is chunked (a chunk = a fixed block of runs, with its own seed), resumable (finished
chunks are kept in ``<out>.parts/`` and skipped on a re-run), sharded (``shard=i,
num_shards=k`` takes every k-th chunk; :func:`merge` joins them) and atomic (every file is
written to a temporary name and renamed). The result depends only on the spec, never on how
the work was split or interrupted.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import os
import shutil
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch

from uavswarm._fingerprint import fingerprint
from uavswarm._io import ArtifactError, atomic_write, read_artifact
from uavswarm._machine import describe
from uavswarm.learning.chunks import ChunkRun
from uavswarm.physics.geometry import GeometryConfig, check_rule
from uavswarm.physics.radio import LINK_MODES, RadioConfig
from uavswarm.planners.ga import GAConfig
from uavswarm.planners.optimize import plan_epoch
from uavswarm.problems.epoch import EpochProblem
from uavswarm.problems.inputs import (
    continuous_test_inputs,
    default_test_inputs_path,
    discrete_runs,
    load_paper_test_inputs,
)

__all__ = [
    "FORMAT_VERSION",
    "DatasetSpec",
    "GADataset",
    "generate",
    "merge",
    "load",
    "run_inputs",
    "seconds_per_run",
    "feature_names",
    "target_names",
]

FORMAT_VERSION = 1
#: the version of the scorer's results, part of every spec's fingerprint: bumped when scoring the
#: same plans gives other results (2: collision checks on float64 pair differences), so that data
#: sets made before are not found under the new names and are made again
SCORER_VERSION = 2
KINDS = ("discrete", "continuous")


@dataclass(frozen=True)
class DatasetSpec:
    """Everything that determines a data set's content: the kind, the rule, the models it is
    scored under (the full ``RadioConfig`` with its antenna, a preset name being shorthand for
    one; the ``GeometryConfig``; the link mode; the rule-3 check), the GA settings, the seed,
    the dtype and which runs.

    ``runs``: None for all runs of the kind, or (start, stop, step) to take a slice of them (for
    small sets). ``test_inputs``: for ``continuous``, a csv path (default: the authors' inputs)
    or ``"random"`` for 10 formations x 10 jammers drawn with the seed.
    """

    kind: str = "discrete"
    rule: int = 1
    radio: RadioConfig | str = "standard"
    ga: GAConfig = field(default_factory=GAConfig)
    seed: int = 0
    chunk_runs: int = 1820
    runs: tuple[int, int, int] | None = None
    test_inputs: str | None = None
    orderings: bool = True
    continuous_rule3: bool = True
    links: str = "routed"
    geometry: GeometryConfig = field(default_factory=GeometryConfig)
    dtype: str = "float32"
    #: the teacher that plans each run: None for the GA of ``ga``; otherwise another planner's
    #: configuration as ``uavswarm.planners.optimize.planner_to_dict`` writes it (CMA-ES, a hybrid, the
    #: gradient planner: ``{"kind": "gradient", ...}``)
    planner: dict | None = None

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"unknown data-set kind {self.kind!r}; expected one of {list(KINDS)}")
        check_rule(self.rule)
        object.__setattr__(self, "radio", RadioConfig.from_dict(self.radio))
        object.__setattr__(self, "geometry", GeometryConfig.from_dict(self.geometry))
        if not (isinstance(self.chunk_runs, int) and self.chunk_runs >= 1):
            raise ValueError(f"chunk_runs must be an int >= 1, got {self.chunk_runs!r}")
        if self.dtype not in ("float32", "float64"):
            raise ValueError(f"DatasetSpec.dtype must be 'float32' or 'float64', got {self.dtype!r}")
        if self.links not in LINK_MODES:
            raise ValueError(f"DatasetSpec.links must be one of {list(LINK_MODES)}, got {self.links!r}")

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        d["ga"] = dataclasses.asdict(self.ga)
        d["radio"], d["geometry"] = self.radio.to_dict(), self.geometry.to_dict()
        d["runs"] = list(self.runs) if self.runs is not None else None
        if self.planner is None:  # the GA teacher: no planner entry
            d.pop("planner")
        d["scorer"] = SCORER_VERSION
        return d

    @property
    def teacher(self) -> str:
        return "ga" if self.planner is None else str(self.planner["kind"])

    def planner_config(self):
        """The teacher's configuration object (a GAConfig, CMAESConfig, HybridConfig or GradientConfig)."""
        if self.planner is None:
            return self.ga
        from uavswarm.planners.optimize import planner_from_dict

        return planner_from_dict(self.planner)

    @classmethod
    def from_dict(cls, d: dict) -> DatasetSpec:
        d = dict(d)
        d.pop("scorer", None)
        d["ga"] = GAConfig(**d["ga"])
        d["runs"] = tuple(d["runs"]) if d.get("runs") is not None else None
        return cls(**d)

    def world(self) -> dict:
        """The models the set was scored under (compare with ``RunConfig.world()``)."""
        return {
            "radio": self.radio.to_dict(),
            "geometry": self.geometry.to_dict(),
            "links": self.links,
            "continuous_rule3": self.continuous_rule3,
        }

    def fingerprint(self) -> str:
        return fingerprint(self.to_dict(), 16)

    def problem(self, starts, jammer, device=None, dtype=None) -> EpochProblem:
        """The spec's one-epoch problems for these starts and jammers (in the spec's dtype unless
        ``dtype`` says otherwise)."""
        dt = dtype or (torch.float64 if self.dtype == "float64" else torch.float32)
        return EpochProblem(
            starts.to(device, dt),
            jammer.to(device, dt),
            self.rule,
            self.radio,
            self.geometry,
            continuous_rule3=self.continuous_rule3,
            links=self.links,
        )


def run_inputs(spec: DatasetSpec):
    """(starts [R, N, 2], jammer [R, 2]) of the spec's GA runs, in run order."""
    if spec.kind == "discrete":
        starts, jam = discrete_runs(spec.geometry)
    elif spec.test_inputs == "random":
        starts, jam = continuous_test_inputs(generator=torch.Generator().manual_seed(spec.seed), geometry=spec.geometry)
    else:
        starts, jam = load_paper_test_inputs(spec.test_inputs or default_test_inputs_path(), geometry=spec.geometry)
    if spec.runs is not None:
        sl = slice(*spec.runs)
        starts, jam = starts[sl], jam[sl]
    return starts, jam


def feature_names(n_uavs: int = 4) -> list[str]:
    return ["jammer_x", "jammer_y"] + [f"start_{c}{i}" for i in range(1, n_uavs + 1) for c in "xy"]


def target_names(n_uavs: int = 4) -> list[str]:
    return [f"final_{c}{i}" for i in range(1, n_uavs + 1) for c in "xy"]


def _atomic_savez(path: str, **arrays) -> None:
    atomic_write(path, lambda f: np.savez_compressed(f, **arrays), suffix=".npz")


def _chunk_run(spec: DatasetSpec, out_path: str, runs: int) -> ChunkRun:
    """The chunks of ``spec``'s data set at ``out_path`` (``runs`` runs in chunks of ``spec.chunk_runs``)."""
    return ChunkRun(
        out_path + ".parts",
        spec.fingerprint(),
        -(-runs // spec.chunk_runs),
        lambda i: _chunk_rows(spec, runs, i),
        _CHUNK_KEYS,
        spec.to_dict(),
    )


def _chunk_rows(spec: DatasetSpec, runs: int, i: int) -> int:
    """How many of the ``runs`` runs chunk ``i`` holds."""
    return min(spec.chunk_runs, runs - i * spec.chunk_runs)


def _chunk_slice(spec: DatasetSpec, runs: int, i: int) -> slice:
    """The runs of chunk ``i`` among ``runs``."""
    return slice(i * spec.chunk_runs, min(runs, (i + 1) * spec.chunk_runs))


def _chunk_seed(seed: int, i: int) -> int:
    return (seed * 1_000_003 + i * 7_919 + 12_345) % (2**63 - 1)


def _solve_chunk(spec: DatasetSpec, starts, jam, i: int, device) -> dict:
    prob = spec.problem(starts, jam, device)
    gen = torch.Generator(device=device).manual_seed(_chunk_seed(spec.seed, i))
    t0 = time.perf_counter()
    planner = spec.planner_config()
    sol = plan_epoch(prob, planner, generator=gen, discrete=spec.kind == "discrete", dtype=prob.starts.dtype)
    seconds = time.perf_counter() - t0
    sc = sol.score
    return {
        "starts": starts.cpu().numpy().astype(np.float32),
        "jammer": jam.cpu().numpy().astype(np.float32),
        "finals": sol.finals.cpu().numpy().astype(np.float32),
        "fitness": sc.fitness.cpu().numpy().astype(np.float64),
        "c_avg": sc.c_avg.cpu().numpy().astype(np.float64),
        "c_min": sc.c_min.cpu().numpy().astype(np.float64),
        "feasible": sc.feasible.cpu().numpy(),
        "seconds": np.full(starts.shape[0], seconds / starts.shape[0]),  # GA wall time per run
    }


_CHUNK_KEYS = ("starts", "jammer", "finals", "fitness", "c_avg", "c_min", "feasible", "seconds")


def _progress_bar(total: int, desc: str, enabled: bool):
    if not enabled:
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency
        return None
    return tqdm(total=total, desc=desc, unit="run", file=sys.stderr, dynamic_ncols=True)


def generate(
    spec: DatasetSpec,
    out_path: str,
    *,
    shard: int | None = None,
    num_shards: int = 1,
    device: str | torch.device = "cpu",
    progress: bool = True,
    max_chunks: int | None = None,
) -> str | None:
    """Generate (or resume) a data set into ``out_path`` (.npz). Returns the path once the file
    is complete, or None when this call did only part of the work (a shard, or ``max_chunks``).

    Chunks already in ``<out_path>.parts/`` are skipped, so an interrupted run picks up where it
    stopped. With ``num_shards = k``, shard i solves chunks i, i+k, ... and any call that finds
    every chunk present merges them. ``max_chunks`` stops after solving that many chunks.
    """
    if not (isinstance(num_shards, int) and num_shards >= 1):
        raise ValueError(f"num_shards must be an int >= 1, got {num_shards!r}")
    if shard is not None and not (isinstance(shard, int) and 0 <= shard < num_shards):
        raise ValueError(f"shard must be an int in [0, {num_shards}), got {shard!r}")
    if os.path.exists(out_path):  # already complete (e.g. merged by another shard)
        existing = _file_fingerprint(out_path)
        if existing == spec.fingerprint():
            return out_path
        raise ValueError(
            f"{out_path} exists and holds another data-set spec (fingerprint {existing}, this spec "
            f"{spec.fingerprint()}); use another output path or delete it"
        )
    starts, jam = run_inputs(spec)
    r = starts.shape[0]
    chunks = _chunk_run(spec, out_path, r)
    chunks.open()
    mine = [i for i in range(chunks.n_chunks) if shard is None or i % num_shards == shard]
    bar = _progress_bar(
        sum(chunks.rows(i) for i in mine), f"data set {spec.kind} rule {spec.rule} ({spec.teacher})", progress
    )

    def solve(i: int) -> dict:
        sl = _chunk_slice(spec, r, i)
        return _solve_chunk(spec, starts[sl], jam[sl], i, torch.device(device))

    try:
        chunks.run(solve, shard=shard, num_shards=num_shards, max_chunks=max_chunks, progress=bar)
    finally:
        if bar is not None:
            bar.close()
    if chunks.complete() and chunks.take_merge_lock():
        return merge(spec, out_path)
    return None


def seconds_per_run(data: GADataset, log: Callable = print, device: str | torch.device = "cpu") -> float:
    """The planner's wall time per run of ``data`` on this machine: the time the set keeps when it
    was made here (its ``meta["machine"]`` is this one's); otherwise, as for the shipped test sets,
    its runs planned again now chunk by chunk as :func:`generate` plans them (the plans are dropped:
    the set's own stay) and timed."""
    stored = data.meta.get("ga_seconds_per_run")
    if stored is not None and data.meta.get("machine") == describe():
        return float(stored)
    spec = data.spec
    starts, jam = run_inputs(spec)
    r = starts.shape[0]
    log(
        f"[timing] {os.path.basename(data.path)} was made "
        + (f"on {data.meta['machine']}" if data.meta.get("machine") else "without a machine's name")
        + f": its {r} runs planned again here to time them"
    )
    seconds = 0.0
    for i in range(-(-r // spec.chunk_runs)):  # the chunks generate() plans
        sl = _chunk_slice(spec, r, i)
        seconds += float(_solve_chunk(spec, starts[sl], jam[sl], i, torch.device(device))["seconds"].sum())
    return seconds / r


def _file_fingerprint(path: str) -> str | None:
    try:
        with np.load(path, allow_pickle=False) as z:
            return json.loads(str(z["meta"])).get("fingerprint")
    except (OSError, KeyError, ValueError):
        return None


def merge(spec: DatasetSpec, out_path: str, *, keep_parts: bool = False) -> str:
    """Join the chunks in ``<out_path>.parts/`` into the data-set file (atomically)."""
    starts, _ = run_inputs(spec)
    chunks = _chunk_run(spec, out_path, starts.shape[0])
    runs = chunks.columns(out_path, ArtifactError)
    arrays = expand_orderings(runs, spec.orderings)
    meta = {
        "format_version": FORMAT_VERSION,
        "spec": spec.to_dict(),
        "fingerprint": spec.fingerprint(),
        "torch": torch.__version__,
        "numpy": np.__version__,
        "ga_seconds_per_run": float(runs["seconds"].mean()) if "seconds" in runs else None,
        "machine": describe(),  # where that time holds (seconds_per_run)
    }
    _atomic_savez(
        out_path,
        **arrays,
        rule=np.int64(spec.rule),
        seed=np.int64(spec.seed),
        format_version=np.int64(FORMAT_VERSION),
        meta=np.array(json.dumps(meta)),
    )
    if not keep_parts:  # the data set is complete and on disk: the chunks (and any stray temp files) can go
        shutil.rmtree(chunks.parts)
    return out_path


def expand_orderings(runs: dict, orderings: bool = True) -> dict:
    """Per-run arrays -> rows, each run repeated with every ordering of its UAV indices."""
    r, n = runs["starts"].shape[:2]
    perms = np.array(list(itertools.permutations(range(n))) if orderings else [tuple(range(n))])
    q = perms.shape[0]
    starts = runs["starts"][:, perms]  # [R, Q, N, 2]
    finals = runs["finals"][:, perms]
    jam = np.repeat(runs["jammer"][:, None], q, axis=1)
    features = np.concatenate([jam, starts.reshape(r, q, 2 * n)], axis=-1).reshape(r * q, 2 + 2 * n)
    rep = lambda a: np.repeat(a, q)  # noqa: E731
    return {
        "features": features.astype(np.float32),
        "targets": finals.reshape(r * q, 2 * n).astype(np.float32),
        "fitness": rep(runs["fitness"]),
        "c_avg": rep(runs["c_avg"]),
        "c_min": rep(runs["c_min"]),
        "feasible": rep(runs["feasible"]),
        "run_index": rep(np.arange(r)),
        "perm_index": np.tile(np.arange(q), r),
        "permutations": perms,
        "feature_names": np.array(feature_names(n)),
        "target_names": np.array(target_names(n)),
    }


@dataclass
class GADataset:
    """A loaded data set: features [R, 2 + 2N], targets [R, 2N], fitness / c_avg / c_min /
    feasible / run_index / perm_index [R] (numpy arrays or torch tensors), and its metadata."""

    features: object
    targets: object
    fitness: object
    c_avg: object
    c_min: object
    feasible: object
    run_index: object
    perm_index: object
    rule: int
    seed: int
    spec: DatasetSpec
    feature_names: list[str]
    target_names: list[str]
    path: str
    meta: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.fitness)

    def to_problem(self, dtype=None):
        """(EpochProblem over every row, the GA's finals [R, N, 2]) for scoring plans on this set,
        under the models the set was made with (its spec's radio, geometry, links, rule-3 check)."""
        dt = dtype or (torch.float64 if self.spec.dtype == "float64" else torch.float32)
        f = torch.as_tensor(np.asarray(self.features), dtype=dt)
        n = (f.shape[1] - 2) // 2
        prob = self.spec.problem(f[:, 2:].reshape(-1, n, 2), f[:, :2], dtype=dt)
        return prob, torch.as_tensor(np.asarray(self.targets), dtype=dt).reshape(-1, n, 2)

    def check_world(self, world: dict, where: str = "this run") -> None:
        """Raise naming both when the set was made under other models than ``world``."""
        check_same_world(self.spec.world(), world, f"GA data set {self.path!r}", where)

    def subset(self, rows) -> GADataset:
        """The rows selected by an index or boolean mask (e.g. ``d.subset(d.run_index % 5 == 0)``)."""
        cols = ("features", "targets", "fitness", "c_avg", "c_min", "feasible", "run_index", "perm_index")
        return dataclasses.replace(self, **{k: getattr(self, k)[rows] for k in cols})


def load(path: str, *, as_tensors: bool = False) -> GADataset:
    """Load a data set written by :func:`generate` (numpy arrays, or torch tensors)."""
    if not os.path.exists(path):
        raise FileNotFoundError(
            f"GA data set not found: {path!r} (generate it with uavswarm.learning.datasets.generate)"
        )

    def read(p):
        with np.load(p, allow_pickle=False) as z:
            version = int(z["format_version"]) if "format_version" in z.files else None
            if version != FORMAT_VERSION:
                raise ArtifactError(
                    f"{p!r} has data-set format version {version}, this uavswarm reads {FORMAT_VERSION}"
                )
            meta = json.loads(str(z["meta"]))
            cols = {
                k: z[k]
                for k in ("features", "targets", "fitness", "c_avg", "c_min", "feasible", "run_index", "perm_index")
            }
            return meta, cols, (list(z["feature_names"]), list(z["target_names"])), int(z["rule"]), int(z["seed"])

    meta, cols, names, rule, seed = read_artifact(path, "GA data set", read)
    if as_tensors:
        cols = {k: torch.from_numpy(v) for k, v in cols.items()}
    return GADataset(
        **cols,
        rule=rule,
        seed=seed,
        spec=DatasetSpec.from_dict(meta["spec"]),
        feature_names=[str(s) for s in names[0]],
        target_names=[str(s) for s in names[1]],
        path=path,
        meta=meta,
    )


def describe_world(world: dict) -> str:
    radio = RadioConfig.from_dict(world["radio"])
    return (
        f"{radio.describe()}, geometry {fingerprint(world['geometry'])}, links={world['links']}, "
        f"continuous_rule3={world['continuous_rule3']}"
    )


def check_same_world(stored: dict, expected: dict, what: str, where: str = "this run") -> None:
    """Raise :class:`ArtifactError` naming both configurations when ``stored != expected``."""
    if fingerprint(stored) != fingerprint(expected):
        raise ArtifactError(
            f"{what} was made under {describe_world(stored)} [world {fingerprint(stored)}], "
            f"but {where} uses {describe_world(expected)} [world {fingerprint(expected)}]"
        )


def main(argv=None) -> None:
    """``python -m uavswarm.learning.datasets``: generate (or resume) a GA data set from the command line."""
    import argparse

    ap = argparse.ArgumentParser(
        prog="python -m uavswarm.learning.datasets", description="Generate a GA data set (resumable)."
    )
    ap.add_argument("out", help="output .npz path")
    ap.add_argument("--kind", default="discrete", choices=list(KINDS))
    ap.add_argument("--rule", type=int, default=1)
    ap.add_argument("--radio", default="standard", choices=list(RadioConfig.PRESETS))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--population", type=int, default=GAConfig.population)
    ap.add_argument("--generations", type=int, default=GAConfig.generations)
    ap.add_argument("--chunk-runs", type=int, default=DatasetSpec.chunk_runs)
    ap.add_argument("--runs", type=int, nargs=3, metavar=("START", "STOP", "STEP"), help="a slice of the runs")
    ap.add_argument("--test-inputs", default=None, help="continuous: csv path or 'random'")
    ap.add_argument("--shard", type=int, default=None)
    ap.add_argument("--num-shards", type=int, default=1)
    ap.add_argument("--device", default="cpu")
    a = ap.parse_args(argv)
    spec = DatasetSpec(
        kind=a.kind,
        rule=a.rule,
        radio=a.radio,
        seed=a.seed,
        chunk_runs=a.chunk_runs,
        ga=GAConfig(population=a.population, generations=a.generations),
        runs=tuple(a.runs) if a.runs else None,
        test_inputs=a.test_inputs,
    )
    done = generate(spec, a.out, shard=a.shard, num_shards=a.num_shards, device=a.device)
    print(
        f"wrote {done}" if done else f"shard {a.shard} of {a.num_shards} done; {a.out} is written once all shards are"
    )


if __name__ == "__main__":
    main()
