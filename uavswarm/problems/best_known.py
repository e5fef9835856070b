"""uavswarm.problems.best_known: the best plan any planner has found, scene by scene.

``assets/best_known.csv`` holds, for each configuration of the models (radio, geometry, link mode,
rule-3 check) and collision rule, and each test scene (its jammer and its starts as a set: the
24 orderings of one of the authors' scenes are one scene), the fittest feasible plan found so
far, which planner found it, and its finals. ``python scripts/best_known.py`` fills it (long
searches, and every row of an evaluation); ``evaluate.py`` reports each row's gap to it
(``best_known_ratio``: the mean of F / F_best over the rows whose scene is in the table;
``within_5pct_best``: the share of rows with a feasible plan at least 0.95 F_best).

A scene is keyed by its jammer and its starts sorted by x then y, rounded to a millimetre; its
finals are stored in that sorted order, so a relabelled scene's plan is the stored plan
renumbered.
"""

from __future__ import annotations

import csv
import os

import numpy as np
import torch

from uavswarm._fingerprint import fingerprint
from uavswarm._io import atomic_write
from uavswarm.problems.worlds import canonical_order

__all__ = ["BestKnown", "models_key", "scene_keys", "default_best_known_path"]


def default_best_known_path() -> str:
    """``assets/best_known.csv`` of the checkout (override: UAVSWARM_BEST_KNOWN)."""
    env = os.environ.get("UAVSWARM_BEST_KNOWN")
    if env:
        return env
    here = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    return os.path.join(here, "assets", "best_known.csv")


def models_key(world: dict, rule: int) -> str:
    """The key of a configuration of the models (``RunConfig.world()`` / ``DatasetSpec.world()``) and a rule."""
    return fingerprint({"world": world, "rule": int(rule)})


def scene_keys(starts: torch.Tensor, jammer: torch.Tensor) -> tuple[list[str], torch.Tensor]:
    """(one key per scene, the canonical order [S, N]) of scenes with starts [S, N, 2] and one jammer [S, 2]."""
    order = canonical_order(starts)
    canon = starts.gather(1, order.unsqueeze(-1).expand_as(starts)).reshape(starts.shape[0], -1)
    vals = torch.cat([jammer.reshape(starts.shape[0], -1).to(canon.dtype), canon], 1).double().cpu().numpy()
    return [",".join(f"{v:.3f}" for v in row) for row in vals], order


class BestKnown:
    """The table of best known plans (see the module docstring): ``entries[(models, scene)]`` ->
    {"rule", "fitness", "planner", "finals": [N, 2] and "starts": [N, 2] in the scene's canonical
    order, "jammer": [2]}, the coordinates as the plan was scored (float32 values, written exactly)."""

    def __init__(self, entries: dict | None = None):
        self.entries: dict[tuple[str, str], dict] = entries or {}

    @classmethod
    def load(cls, path: str | None = None) -> BestKnown:
        path = path or default_best_known_path()
        if not os.path.exists(path):
            return cls()
        entries = {}
        with open(path, newline="") as f:
            for line, row in enumerate(csv.DictReader(f), start=2):
                try:
                    finals = np.array([float(v) for v in row["finals"].split(",")]).reshape(-1, 2)
                    entries[(row["models"], row["scene"])] = {
                        "rule": int(row["rule"]),
                        "fitness": float(row["fitness"]),
                        "planner": row["planner"],
                        "finals": finals,
                        "starts": np.array([float(v) for v in row["starts"].split(",")]).reshape(-1, 2),
                        "jammer": np.array([float(v) for v in row["jammer"].split(",")]),
                    }
                except (KeyError, ValueError) as e:
                    raise ValueError(f"{path}, line {line}: not a best-known row ({e})") from None
        return cls(entries)

    def fingerprint(self) -> str:
        """A fingerprint of every entry (a resumed evaluation's rows must have read the same table)."""
        return fingerprint(
            sorted(
                (m, k, e["rule"], repr(float(e["fitness"])), [repr(float(v)) for v in np.ravel(e["finals"])])
                for (m, k), e in self.entries.items()
            )
        )

    def save(self, path: str | None = None) -> None:
        path = path or default_best_known_path()

        def write(f):
            w = csv.writer(f)
            w.writerow(["models", "rule", "scene", "fitness", "planner", "finals", "starts", "jammer"])
            for (models, scene), e in sorted(self.entries.items(), key=lambda kv: (kv[1]["rule"], kv[0])):
                exact = [
                    ",".join(repr(float(v)) for v in np.asarray(e[c]).reshape(-1))
                    for c in ("finals", "starts", "jammer")
                ]
                w.writerow([models, e["rule"], scene, repr(float(e["fitness"])), e["planner"], *exact])

        atomic_write(path, write, binary=False, suffix=".csv")

    def fitness(self, models: str, starts: torch.Tensor, jammer: torch.Tensor) -> np.ndarray:
        """[S]: the best known fitness of each scene under ``models`` (NaN where none is known)."""
        keys, _ = scene_keys(starts, jammer)
        return np.array([self.entries.get((models, k), {}).get("fitness", np.nan) for k in keys], dtype=np.float64)

    def merge(
        self,
        models: str,
        rule: int,
        starts: torch.Tensor,
        jammer: torch.Tensor,
        finals: torch.Tensor,
        fitness,
        feasible,
        planner: str,
    ) -> int:
        """Keep each feasible plan that beats the scene's best known one; returns how many did."""
        keys, order = scene_keys(starts, jammer)
        canon = finals.gather(1, order.unsqueeze(-1).expand_as(finals)).double().cpu().numpy()
        canon_starts = starts.gather(1, order.unsqueeze(-1).expand_as(starts)).double().cpu().numpy()
        jam = jammer.reshape(starts.shape[0], -1).double().cpu().numpy()
        fitness = np.asarray(fitness, dtype=np.float64)
        feasible = np.asarray(feasible, dtype=bool)
        better = 0
        for i, k in enumerate(keys):
            old = self.entries.get((models, k))
            if feasible[i] and np.isfinite(fitness[i]) and (old is None or fitness[i] > old["fitness"]):
                self.entries[(models, k)] = {
                    "rule": int(rule),
                    "fitness": float(fitness[i]),
                    "planner": planner,
                    "finals": canon[i],
                    "starts": canon_starts[i],
                    "jammer": jam[i],
                }
                better += 1
        return better
