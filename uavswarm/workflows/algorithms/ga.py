"""algo=ga: the batched GA. ``train`` runs the configured scenario, or builds a GA data set
(``algo.task=dataset``); ``plan`` gives the test set's own GA finals (the paper-budget GA row)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from ... import datasets as ds
from ... import registry
from ...ga import GAConfig
from .. import artifacts
from ..evaluation import Plan

TASKS = ("scenario", "dataset")


@dataclass(frozen=True)
class Params(GAConfig):
    """The GA's settings (``GAConfig``) and what to run with them."""

    #: scenario: run ``scenario=<name>``; dataset: build the GA data set of the rule
    task: str = "scenario"
    #: task=dataset: discrete (12,740 runs on the grids) | continuous (the test inputs)
    kind: str = "discrete"
    #: task=dataset: this job's shard (with num_shards > 1; the last one to finish merges)
    shard: int | None = None
    num_shards: int = 1

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.task not in TASKS:
            raise ValueError(f"task must be one of {list(TASKS)}, got {self.task!r}")
        if self.kind not in ds.KINDS:
            raise ValueError(f"kind must be one of {list(ds.KINDS)}, got {self.kind!r}")
        if isinstance(self.num_shards, bool) or not isinstance(self.num_shards, int) or self.num_shards < 1:
            raise ValueError(f"num_shards must be an int >= 1, got {self.num_shards!r}")
        if self.shard is not None and not (isinstance(self.shard, int) and 0 <= self.shard < self.num_shards):
            raise ValueError(f"shard must be an int in [0, num_shards={self.num_shards}) or null, got {self.shard!r}")
        if self.task == "scenario" and (self.shard is not None or self.num_shards != 1):
            raise ValueError("shard and num_shards split a data set: they need task=dataset")

    def ga_config(self) -> GAConfig:
        return GAConfig(**{f.name: getattr(self, f.name) for f in dataclasses.fields(GAConfig)})


def train(run, run_dir: str, log) -> dict:
    p: Params = run.params
    if p.task == "scenario":
        return registry.scenario(run.scenario).function("run")(run, run_dir, log)
    spec = artifacts.dataset_spec(run, run.rule, p.kind)
    path = artifacts.dataset_path(run, spec)
    log(f"[ga] building the {p.kind} data set for rule {run.rule} into {path}"
        + (f" (shard {p.shard} of {p.num_shards})" if p.shard is not None else ""))
    done = ds.generate(spec, path, shard=p.shard, num_shards=p.num_shards, device=run.device)
    return {"dataset": done, "complete": done is not None, "fingerprint": spec.fingerprint()}


def plan(ctx) -> dict:
    return {"ga": Plan(ctx.ga_finals, ctx.test.meta.get("ga_seconds_per_run") or float("nan"))}
