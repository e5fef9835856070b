"""uavswarm.learning.world_datasets: planner-taught data sets of a world (the supervised learners'
training rows beyond the paper).

:func:`world_dataset` draws scenes of a :class:`~uavswarm.problems.worlds.WorldConfig` with their
own seed (apart from the test scenes), plans them with a GA / CMA-ES / hybrid configuration and
keeps every finished batch, so a rerun resumes; :class:`WorldDataset` is what it returns and
stores.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import torch

from uavswarm.physics.geometry import GeometryConfig
from uavswarm.physics.radio import RadioConfig
from uavswarm.problems.epoch import EpochProblem
from uavswarm.problems.worlds import WorldConfig, feature_names, target_names, world_features

__all__ = ["WorldDataset", "world_dataset"]


@dataclass
class WorldDataset:
    """Rows of a world: features (:func:`world_features`), the teacher's finals in canonical
    order [M, N D], and what made them (``meta``: world, rule, teacher, models, seed)."""

    features: np.ndarray
    targets: np.ndarray
    meta: dict

    def __len__(self) -> int:
        return self.features.shape[0]

    def save(self, path: str) -> str:
        import json

        import numpy as np

        from uavswarm._io import atomic_write

        return atomic_write(
            path,
            lambda f: np.savez(f, features=self.features, targets=self.targets, meta=np.array(json.dumps(self.meta))),
            suffix=".npz",
        )

    @classmethod
    def load(cls, path: str) -> WorldDataset:
        import json

        import numpy as np

        from uavswarm._io import ArtifactError, read_artifact

        def read(p):
            with np.load(p) as z:
                if set(z.files) != {"features", "targets", "meta"}:
                    raise ArtifactError(f"{p!r} is not a uavswarm world data set (arrays {z.files})")
                return cls(z["features"], z["targets"], json.loads(str(z["meta"])))

        return read_artifact(path, "world data set", read)


def world_dataset(
    world: WorldConfig,
    rule: int,
    planner,
    *,
    rows: int,
    radio: RadioConfig,
    geometry: GeometryConfig,
    seed: int = 0,
    links: str = "routed",
    continuous_rule3: bool = True,
    batch: int = 500,
    path: str | None = None,
    teacher: str = "",
    progress: bool = True,
) -> WorldDataset:
    """``rows`` scenes of the world (drawn with their own seed, apart from the test scenes) under
    the base ``geometry`` (scaled with N and lifted to 3-D here, as :meth:`WorldConfig.geometry` does),
    planned by ``planner`` (a GA / CMA-ES / hybrid configuration, planned through the planner table:
    ``planners.optimize.plan_epoch``), in batches of ``batch``. With ``path`` every finished batch is
    kept in ``<path>.parts/`` (:class:`uavswarm.learning.chunks.ChunkRun`: each batch proves its index
    and the job's fingerprint) and a rerun resumes from them; the data set itself is written
    atomically at the end. Without ``path`` the batches live in a temporary folder."""
    import json
    import shutil
    import sys
    import tempfile

    from tqdm.auto import tqdm

    from uavswarm._fingerprint import fingerprint
    from uavswarm.learning.chunks import ChunkRun
    from uavswarm.planners.optimize import plan_epoch, planner_to_dict

    if isinstance(rows, bool) or not isinstance(rows, int) or rows < 1:
        raise ValueError(f"rows: expected an int >= 1, got {rows!r}")
    geo = world.geometry(geometry)
    meta = {
        "world": world.to_dict(),
        "rule": rule,
        "teacher": teacher,
        "rows": rows,
        "seed": seed,
        "models": {
            "radio": radio.to_dict(),
            "geometry": geo.to_dict(),
            "links": links,
            "continuous_rule3": bool(continuous_rule3),
        },
        "feature_names": feature_names(world),
        "target_names": target_names(world),
        "dims": geo.dims,
    }
    job = {"meta": meta, "planner": planner_to_dict(planner), "batch": batch}

    def solve(b: int) -> dict:
        k = min(batch, rows - b * batch)
        bseed = int(fingerprint({"world_dataset": seed, "batch": b}, 12), 16)  # never the test scenes' stream
        g = torch.Generator().manual_seed(bseed)
        starts, jam, jpath = world.draw(k, geo, radio.min_separation_m, generator=g, dtype=torch.float64)
        ppath = world.draw_powers(k, geo, g)
        prob = EpochProblem(
            starts,
            jam,
            rule,
            radio,
            geo,
            continuous_rule3=continuous_rule3,
            links=links,
            jammer_motion=world.jammer_motion(),
            jammer_path=jpath,
            optimise_nulls=world.nulls == "optimised",
            jammer_power=world.jammer_power(),
            power_path=None if ppath is None else ppath.double(),
        )
        sol = plan_epoch(prob, planner, generator=torch.Generator().manual_seed(bseed + 1), dtype=torch.float64)
        x, order = world_features(prob)
        y = sol.finals.gather(1, order.unsqueeze(-1).expand(*sol.finals.shape))
        return {"features": x.numpy().astype(np.float32), "targets": y.reshape(k, -1).numpy().astype(np.float32)}

    scratch = tempfile.TemporaryDirectory(prefix="uavswarm-world-") if path is None else None
    parts = path + ".parts" if path is not None else os.path.join(scratch.name, "parts")
    chunks = ChunkRun(
        parts,
        fingerprint(job),
        -(-rows // batch),
        lambda b: min(batch, rows - b * batch),
        ("features", "targets"),
        job,
        what="world data set",
        chunk_name="batch",
    )
    chunks.open()
    bar = tqdm(
        total=rows,
        desc=f"world data set {world.label} rule {rule}",
        unit="scene",
        file=sys.stderr,
        dynamic_ncols=True,
        disable=not progress,
    )
    try:
        chunks.run(solve, progress=bar)
        cols = chunks.columns(path or parts, ValueError)
    finally:
        bar.close()
        if scratch is not None:
            scratch.cleanup()
    data = WorldDataset(cols["features"], cols["targets"], json.loads(json.dumps(meta)))  # as stored
    if path is not None:
        data.save(path)
        shutil.rmtree(parts, ignore_errors=True)
    return data
