"""uavswarm.learning.sl: supervised learners (KNN, Random Forest, XGBoost) trained on the GA data sets.

A :class:`SwarmRegressor` maps the features of a data-set row (jammer, then the N start
positions) to the N final positions. Its plans are clipped to the target cell, optionally
repaired against collisions (:func:`uavswarm.physics.geometry.repair_finals`), and scored by the same
kernel as everything else (:func:`uavswarm.problems.metrics.plan_metrics`).

- ``knn``: distance-weighted k-nearest neighbours on standardised features (scikit-learn);
- ``rf``: a Random Forest (scikit-learn, multi-output natively);
- ``xgb``: XGBoost, multi-output, ``tree_method="hist"``, on CUDA when ``device="cuda"``.

Fitted models are saved with their metadata (rule, data-set fingerprint, feature order, library
versions) and refuse data with another feature layout.
"""

from __future__ import annotations

import dataclasses
import gzip
import lzma
import os
import pickle
import time
from dataclasses import dataclass, field

import numpy as np
import torch

from uavswarm._checks import require_ints
from uavswarm._io import ArtifactError, atomic_write, read_artifact
from uavswarm.learning.datasets import GADataset, check_same_world
from uavswarm.problems.epoch import EpochProblem, repair_plan
from uavswarm.problems.metrics import plan_metrics

__all__ = ["SLConfig", "SwarmRegressor", "LEARNERS", "evaluate_learner", "sweep_knn", "MODEL_FORMAT_VERSION"]

LEARNERS = ("knn", "rf", "xgb")
MODEL_FORMAT_VERSION = 1
#: xz preset of the saved models (1: smaller than gzip -9 at a seventh of its time)
MODEL_XZ_PRESET = 1


class _PredictionPickler(pickle.Pickler):
    """Pickles a scikit-learn tree with what ``predict`` reads only: the split of each internal
    node (children, feature, threshold) and the value of each leaf. The nodes' impurities and
    sample counts and the internal nodes' values (what training and ``feature_importances_`` use)
    are written as zeros, which compress to nothing: a forest's file is about a sixth of the
    full pickle's and takes half its time to write. Each tree is copied as it is written, so the
    model in memory keeps everything."""

    def reducer_override(self, obj):
        from sklearn.tree._tree import Tree

        if not isinstance(obj, Tree):
            return NotImplemented
        cls, args, state = obj.__reduce__()
        nodes, values = state["nodes"].copy(), state["values"].copy()
        for name in ("impurity", "n_node_samples", "weighted_n_node_samples"):
            nodes[name] = 0
        values[nodes["left_child"] != -1] = 0.0  # -1: sklearn's TREE_LEAF
        return cls, args, {**state, "nodes": nodes, "values": values}


@dataclass(frozen=True)
class SLConfig:
    """Learner settings. RF trees are depth-limited by default: fully grown trees on 305,760
    rows take gigabytes for little gain."""

    learner: str = "knn"
    k: int = 2
    rf_trees: int = 60
    rf_max_depth: int | None = 24
    rf_min_samples_leaf: int = 2
    xgb_trees: int = 300
    xgb_max_depth: int = 8
    xgb_learning_rate: float = 0.1
    device: str = "cpu"
    #: worker threads of scikit-learn / XGBoost; None: uavswarm's thread policy (uavswarm.threads)
    n_jobs: int | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        if self.learner not in LEARNERS:
            raise ValueError(f"unknown learner {self.learner!r}; expected one of {list(LEARNERS)}")
        if not (isinstance(self.k, int) and self.k >= 1):
            raise ValueError(f"SLConfig.k must be an int >= 1, got {self.k!r}")
        if self.device not in ("cpu", "cuda"):
            raise ValueError(f"SLConfig.device must be 'cpu' or 'cuda', got {self.device!r}")
        require_ints(self, ("rf_trees", "rf_min_samples_leaf", "xgb_trees", "xgb_max_depth"))
        require_ints(self, ("rf_max_depth",), allow_none=True)
        if not (isinstance(self.xgb_learning_rate, (int, float)) and 0 < self.xgb_learning_rate <= 1):
            raise ValueError(f"SLConfig.xgb_learning_rate must lie in (0, 1], got {self.xgb_learning_rate!r}")


def _versions() -> dict:
    import sklearn
    import xgboost

    return {
        "numpy": np.__version__,
        "sklearn": sklearn.__version__,
        "xgboost": xgboost.__version__,
        "torch": torch.__version__,
    }


def _build(cfg: SLConfig):
    from uavswarm import threads

    threads.ensure()
    cfg = dataclasses.replace(cfg, n_jobs=threads.current()) if cfg.n_jobs is None else cfg
    if cfg.learner == "knn":
        from sklearn.neighbors import KNeighborsRegressor
        from sklearn.pipeline import make_pipeline
        from sklearn.preprocessing import StandardScaler

        return make_pipeline(
            StandardScaler(), KNeighborsRegressor(n_neighbors=cfg.k, weights="distance", n_jobs=cfg.n_jobs)
        )
    if cfg.learner == "rf":
        from sklearn.ensemble import RandomForestRegressor

        return RandomForestRegressor(
            n_estimators=cfg.rf_trees,
            max_depth=cfg.rf_max_depth,
            min_samples_leaf=cfg.rf_min_samples_leaf,
            n_jobs=cfg.n_jobs,
            random_state=cfg.seed,
        )
    from xgboost import XGBRegressor

    return XGBRegressor(
        n_estimators=cfg.xgb_trees,
        max_depth=cfg.xgb_max_depth,
        learning_rate=cfg.xgb_learning_rate,
        tree_method="hist",
        device=cfg.device,
        n_jobs=cfg.n_jobs,
        random_state=cfg.seed,
    )


def _fit(model, cfg: SLConfig, x, y, progress: bool):
    """model.fit(x, y), with a progress bar over the trees: RF grows them in steps with
    ``warm_start`` (the same forest as one fit: sklearn draws every tree's seed from one stream),
    XGBoost reports each boosting round through a callback."""
    if not progress or cfg.learner == "knn":
        return model.fit(x, y)
    import sys

    from tqdm.auto import tqdm

    total = cfg.rf_trees if cfg.learner == "rf" else cfg.xgb_trees
    bar = tqdm(total=total, desc=f"fit {cfg.learner}", unit="tree", file=sys.stderr, dynamic_ncols=True)
    try:
        if cfg.learner == "rf":
            model.set_params(warm_start=True)
            for n in range(min(10, total), total + 10, 10):
                model.set_params(n_estimators=min(n, total))
                model.fit(x, y)
                bar.update(model.n_estimators - bar.n)
                if model.n_estimators >= total:
                    break
            model.set_params(warm_start=False)
            return model
        from xgboost.callback import TrainingCallback

        class _Bar(TrainingCallback):
            def after_iteration(self, m, epoch, evals_log):
                bar.update(1)
                return False

        model.set_params(callbacks=[_Bar()])
        model.fit(x, y)
        model.set_params(callbacks=None)  # the fitted model is pickled without the bar
        return model
    finally:
        bar.close()


def _numpy(x) -> np.ndarray:
    if isinstance(x, torch.Tensor):
        return x.detach().cpu().numpy()
    return np.asarray(x)


@dataclass
class SwarmRegressor:
    """A fitted learner from row features [M, 2 + 2N] to finals [M, N, 2]."""

    cfg: SLConfig
    model: object = None
    meta: dict = field(default_factory=dict)

    # -- fitting and prediction ------------------------------------------------------------
    def fit(self, data: GADataset, progress: bool = False) -> SwarmRegressor:
        """Fit on every row of the data set; ``progress`` shows a bar over the trees (RF, XGBoost)."""
        if len(data) == 0:
            raise ValueError(f"cannot fit {self.cfg.learner} on an empty data set ({data.path})")
        x, y = _numpy(data.features).astype(np.float32), _numpy(data.targets).astype(np.float32)
        return self._fit_arrays(
            x,
            y,
            {
                "rule": data.rule,
                "dataset": data.spec.fingerprint(),
                "dataset_path": os.path.abspath(data.path),
                "feature_names": list(data.feature_names),
                "target_names": list(data.target_names),
                "world": data.spec.world(),
            },
            progress,
        )

    def fit_world(self, data, progress: bool = False) -> SwarmRegressor:
        """Fit on a world's data set (:class:`uavswarm.learning.world_datasets.WorldDataset`: N UAVs, J jammers,
        2-D or 3-D, UAVs in canonical order); its plans come from :meth:`plan_world`."""
        from uavswarm._fingerprint import fingerprint

        if len(data) == 0:
            raise ValueError(f"cannot fit {self.cfg.learner} on an empty world data set")
        m = data.meta
        return self._fit_arrays(
            np.asarray(data.features, np.float32),
            np.asarray(data.targets, np.float32),
            {
                "rule": m["rule"],
                "dataset": fingerprint(m),
                "feature_names": m["feature_names"],
                "target_names": m["target_names"],
                "world": m["models"],
                "scenario": m["world"],
                "teacher": m["teacher"],
                "dims": m["dims"],
            },
            progress,
        )

    def _fit_arrays(self, x, y, meta: dict, progress: bool) -> SwarmRegressor:
        t0 = time.perf_counter()
        self.model = _fit(_build(self.cfg), self.cfg, x, y, progress)
        self.meta = {
            "format_version": MODEL_FORMAT_VERSION,
            "learner": self.cfg.learner,
            "config": dataclasses.asdict(self.cfg),
            "rows": int(x.shape[0]),
            **meta,
            "versions": _versions(),
            "fit_seconds": time.perf_counter() - t0,
        }
        return self

    @property
    def dims(self) -> int:
        return self.meta.get("dims", 2)

    @property
    def n_uavs(self) -> int:
        return len(self.meta["target_names"]) // self.dims

    def check_features(self, names) -> None:
        """Raise if a data set's feature order differs from the one this model was fitted on."""
        expected = self.meta.get("feature_names")
        if expected is not None and list(names) != list(expected):
            raise ValueError(
                f"feature layout mismatch: the {self.cfg.learner} model was fitted on {expected}, "
                f"the data has {list(names)}"
            )

    def predict(self, features) -> np.ndarray:
        """Raw predicted finals [M, N, 2] (not clipped)."""
        if self.model is None:
            raise RuntimeError(f"the {self.cfg.learner} model is not fitted: call fit() or SwarmRegressor.load()")
        x = _numpy(features).astype(np.float32)
        n_feat = len(self.meta["feature_names"])
        if x.ndim != 2 or x.shape[1] != n_feat:
            raise ValueError(f"features must have shape [M, {n_feat}] ({self.meta['feature_names']}), got {x.shape}")
        return np.asarray(self.model.predict(x), dtype=np.float32).reshape(x.shape[0], self.n_uavs, self.dims)

    def plan(self, problem: EpochProblem, *, repair: bool = False):
        """Finals [S, N, 2] for the problems' starts and jammers: predicted, clipped to the
        target cell and the speed limit's reach and,
        with ``repair=True``, moved apart to satisfy the problems' rule (under
        their geometry and rule-3 check). Returns (finals, seconds per decision)."""
        if not problem.paper_jammer or problem.n_uavs != self.n_uavs:
            raise ValueError(
                f"this model was fitted on {self.n_uavs} UAVs and one static jammer; the problems have "
                f"{problem.n_uavs} UAVs and {problem.n_jammers} jammer(s) "
                f"({getattr(problem.jammer_motion, 'name', 'static')})"
            )
        starts, jammer = problem.starts, problem.jammer
        feats = torch.cat([jammer, starts.reshape(starts.shape[0], -1)], dim=-1)
        t0 = time.perf_counter()
        finals = problem.within_reach(problem.target_cell.clip(torch.from_numpy(self.predict(feats)).to(starts.dtype)))
        if repair:
            finals = repair_plan(problem, finals)
        return finals, (time.perf_counter() - t0) / max(1, starts.shape[0])

    def plan_world(self, problem: EpochProblem, *, repair: bool = False):
        """Finals [S, N, D] for a world's problems (the model fitted by :meth:`fit_world` on that
        world): predicted in canonical UAV order, put back in the problems' order, clipped to the
        target cell (and altitude band), and with ``repair=True`` (rules 2-3) moved
        apart by the safety layer. Returns (finals, seconds per decision)."""
        from uavswarm.problems.worlds import world_features

        if "scenario" not in self.meta:
            raise ValueError(f"this {self.cfg.learner} model was fitted on the paper's data sets: use plan()")
        t0 = time.perf_counter()
        feats, order = world_features(problem)
        pred = torch.from_numpy(self.predict(feats)).to(problem.starts.dtype)  # canonical order
        finals = torch.empty_like(pred).scatter_(1, order.unsqueeze(-1).expand(*pred.shape), pred)
        lo, hi = problem.geometry.bounds(problem.target_cell)
        finals = torch.maximum(
            torch.minimum(finals, torch.tensor(hi, dtype=finals.dtype)), torch.tensor(lo, dtype=finals.dtype)
        )
        finals = problem.within_reach(finals)
        if repair:
            finals = repair_plan(problem, finals)
        return finals, (time.perf_counter() - t0) / max(1, problem.n_scenarios)

    # -- persistence -------------------------------------------------------------------------
    def save(self, path: str) -> str:
        """Write the model and its metadata atomically: an xz-compressed pickle (load only files
        you trust). A forest's trees are written with what prediction reads only
        (:class:`_PredictionPickler`): the same predictions bit for bit, in about a sixth of the
        space (a Random Forest of the full discrete set: 1.24 GB in memory, about 75 MB on disk, 25 s
        to write, 12 s to read). The model in memory is not changed."""
        if self.model is None:
            raise RuntimeError("nothing to save: the model is not fitted")
        blob = {"meta": self.meta, "cfg": dataclasses.asdict(self.cfg), "model": self.model}

        def write(f):
            with lzma.LZMAFile(f, mode="wb", preset=MODEL_XZ_PRESET) as z:
                _PredictionPickler(z, protocol=pickle.HIGHEST_PROTOCOL).dump(blob)

        return atomic_write(path, write)

    @classmethod
    def load(
        cls, path: str, *, expect_features=None, expect_rule: int | None = None, expect_world: dict | None = None
    ) -> SwarmRegressor:
        """A saved model; a missing or unreadable file, another format version, another feature
        layout, rule or set of models (``expect_world``) raise, naming the file."""

        def read(p):
            with open(p, "rb") as f:
                head = f.read(6)
                f.seek(0)
                if head == b"\xfd7zXZ\x00":  # xz (this version)
                    blob = pickle.load(lzma.LZMAFile(f, mode="rb"))
                elif head[:2] == b"\x1f\x8b":  # gzip, or a plain pickle: earlier versions
                    blob = pickle.load(gzip.GzipFile(fileobj=f, mode="rb"))
                else:
                    blob = pickle.load(f)
            if not isinstance(blob, dict) or "meta" not in blob or "model" not in blob:
                raise ArtifactError(f"{p!r} is not a uavswarm model file")
            return blob

        blob = read_artifact(path, "model file", read)
        meta = blob.get("meta", {})
        if meta.get("format_version") != MODEL_FORMAT_VERSION:
            raise ArtifactError(
                f"{path!r} has model format version {meta.get('format_version')}, "
                f"this uavswarm reads {MODEL_FORMAT_VERSION}"
            )
        obj = cls(SLConfig(**blob["cfg"]), blob["model"], meta)
        if expect_world is not None:
            check_same_world(meta.get("world", {}), expect_world, f"model {path!r}")
        if expect_features is not None:
            obj.check_features(expect_features)
        if expect_rule is not None and meta["rule"] != expect_rule:
            raise ValueError(f"{path!r} was fitted for rule {meta['rule']}, not rule {expect_rule}")
        return obj


def evaluate_learner(model: SwarmRegressor, test: GADataset, *, repair: bool = False) -> dict:
    """The paper's metrics of a learner's plans on every row of a test set (e.g. the continuous
    GA test set, 2,400 rows), under the models the test set was made with: fitness, C_avg,
    C_min, collision %, MED against the GA's finals (the row's targets) and inference time per
    decision. Returns :func:`plan_metrics`' dict."""
    model.check_features(test.feature_names)
    prob, ga_finals = test.to_problem()
    finals, per_decision = model.plan(prob, repair=repair)
    out = plan_metrics(prob, finals, reference_finals=ga_finals, seconds=per_decision * prob.n_scenarios)
    out["finals"] = finals
    return out


def sweep_knn(train: GADataset, test: GADataset, ks=range(1, 16), **kw) -> list[dict]:
    """Fit KNN for each k and evaluate on the test set: [{k, fitness_mean, collision_pct, ...}]."""
    rows = []
    for k in ks:
        m = SwarmRegressor(SLConfig(learner="knn", k=k)).fit(train)
        rows.append({"k": k, **evaluate_learner(m, test, **kw)["summary"]})
    return rows
