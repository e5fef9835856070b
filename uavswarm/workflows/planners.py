"""What the planners (algo=ga | cmaes | gradient) share: the task fields (run a scenario, or
build a data set with this planner as the teacher), their train, and their evaluation row (the
continuous test set planned by that teacher)."""

from __future__ import annotations

from dataclasses import dataclass

from uavswarm.learning import datasets as ds
from uavswarm.workflows import artifacts, registry
from uavswarm.workflows.evaluation import Plan

TASKS = ("scenario", "dataset")


@dataclass(frozen=True)
class TaskFields:
    #: scenario: run ``scenario=<name>``; dataset: build the GA data set of the rule with this teacher
    task: str = "scenario"
    #: task=dataset: discrete (12,740 runs on the grids) | continuous (the test inputs)
    kind: str = "discrete"
    #: task=dataset: this job's shard (with num_shards > 1; the last one to finish merges)
    shard: int | None = None
    num_shards: int = 1

    def check_task(self) -> None:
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


def train(run, run_dir: str, log) -> dict:
    p = run.params
    if p.task == "scenario":
        return registry.scenario(run.scenario).function("run")(run, run_dir, log)
    spec = artifacts.dataset_spec(run, run.rule, p.kind, planner=artifacts.planner_of(run, run.algo, run.rule))
    path = artifacts.dataset_path(run, spec)
    log(
        f"[{run.algo}] building the {p.kind} data set for rule {run.rule} ({spec.teacher} teacher) into {path}"
        + (f" (shard {p.shard} of {p.num_shards})" if p.shard is not None else "")
    )
    done = ds.generate(spec, path, shard=p.shard, num_shards=p.num_shards, device=run.device)
    return {"dataset": done, "complete": done is not None, "fingerprint": spec.fingerprint()}


def make_plan_problem(name: str):
    """Plan any one-epoch problems with this planner under the run's settings for their rule
    (the rows of a world's table, ``Entry.worlds``, and of the held-out sets)."""

    def plan_problem(run, prob) -> Plan:
        import torch

        from uavswarm.planners.optimize import plan_epoch

        g = torch.Generator(device=run.device).manual_seed(run.seed)
        sol = plan_epoch(prob, artifacts.planner_of(run, name, prob.rule), generator=g, dtype=prob.starts.dtype)
        nulls = sol.nulls.to(prob.starts.dtype).cpu() if prob.optimise_nulls else None  # its chosen nulls
        return Plan(sol.finals.to(prob.starts.dtype).cpu(), sol.seconds / prob.n_scenarios, nulls)

    return plan_problem


def make_plan(name: str):
    """The evaluation row of a planner: its plans for the test inputs (the continuous set it
    teaches), or a held-out set's planned now."""

    def plan(ctx) -> dict:
        if ctx.heldout:  # no test set behind a held-out set's problems: plan them now
            return {name: make_plan_problem(name)(ctx.run, ctx.problem)}
        spec = artifacts.dataset_spec(
            ctx.run, ctx.rule, "continuous", planner=artifacts.planner_of(ctx.run, name, ctx.rule)
        )
        test = artifacts.find_or_make(ctx.run, spec, ctx.log, f"the {name}-planned test set")
        if test.features.shape != ctx.test.features.shape or (test.features != ctx.test.features).any():
            raise ValueError(f"the {name} test set's rows are not the GA test set's: {test.path!r}")
        _, finals = test.to_problem(ctx.problem.starts.dtype)
        return {name: Plan(finals, ds.seconds_per_run(test, ctx.log))}

    return plan
