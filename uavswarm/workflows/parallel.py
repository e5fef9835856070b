"""An evaluation's units side by side, in worker processes (``eval.jobs``).

Each (rule, algorithm) unit of ``python evaluate.py`` plans and scores one row group of one rule's
test set (and of each held-out set), and keeps it in the output folder as it finishes
(:class:`uavswarm.workflows.outputs.RunOutputs`), exactly as the sequential loop keeps it. So
``eval.jobs`` worker processes take one unit each at a time, and the parent then runs that loop as
usual: it finds every unit kept and writes the tables, samples and figures from them, so the
outputs are the sequential run's, in the same order (to the rounding a thread count changes:
torch's reductions).

What units share on disk (a rule's test set, the discrete data set of KNN, RF and XGBoost, the
drawn scenes of the ``(drawn scenes)`` learners, the ``best`` row's plans that ``waypoints`` starts
from) is built once, under a build lock (:func:`uavswarm._io.found_or_built`), so any order gives
the same outputs. The order only decides the wall time: the units that share an artefact
(``Entry.shares``) wait for the first of them, which builds it, rather than for its lock, and the
work goes costliest first (``Entry.cost``: a builder counts with the units that wait for it;
then rule 3, 2, 1). Measured on 2 cores (``python evaluate.py radio=released`` from empty
folders): by whole rules one worker held rule 2 then rule 1, 710 s of the units' 1,270 s, and the
run took 744 s; by units the run takes within 5 % of half the units' total (468 s for 888 s, and
409 s for 782 s, in two regenerations of the docs' results).

A scenario whose units depend on one another within a rule (a world's rows measure their MED
against the GA's plans) is scheduled by whole rules (``by_rule=True``).

Why processes: torch's small batched kernels use a second thread poorly (measured here on 2
cores: the exhaustive teacher 1.29x and the GA 1.11x faster on two threads than on one), while
two one-thread processes run 1.55x and 1.6x the two-thread rate. Under ``threads=auto`` each
worker takes its share of the cores while it works (:mod:`uavswarm.threads`; the parent stands
aside while it waits, a worker between its units too), so a worker left alone takes both; under
``threads=n`` the workers split n threads.

A unit that fails stops the evaluation after the running ones finish: every unit finished by
then is kept, and a rerun continues from them (``eval.resume``).
"""

from __future__ import annotations

import dataclasses
import multiprocessing
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

from uavswarm import threads
from uavswarm.workflows import registry
from uavswarm.workflows.config import RunConfig

__all__ = ["jobs_for", "evaluate_units", "RULE_COST", "Task", "tasks_for"]

#: the rules from the costliest: rule 3's continuous closest approach and its repair, then rule
#: 2's repair (``timing.csv`` of ``python evaluate.py radio=released``: 560 s, 480 s and 230 s)
RULE_COST = {3: 0, 2: 1, 1: 2}


@dataclasses.dataclass(frozen=True)
class Task:
    """One worker's piece: ``key`` is (rule, algorithm), or (rule,) for a whole rule; ``after``
    the key of the task that builds what it reads (None: none); ``cost`` orders the work."""

    key: tuple
    after: tuple | None = None
    cost: float = 0.0

    def describe(self) -> str:
        return f"rule {self.key[0]}" + (f", {self.key[1]}" if len(self.key) > 1 else "")


def tasks_for(missing: Sequence[tuple[int, str]], algorithms: Sequence[str], by_rule: bool = False) -> list[Task]:
    """The tasks that compute the ``missing`` (rule, algorithm) units, in the order a free worker
    takes them (the first whose ``after`` is done). By unit: of the missing units of one rule that
    share an artefact (``Entry.shares``), the first in ``algorithms``' order builds it and the
    others come after it; a task's cost is its entry's, a builder's with its followers'. By rule:
    one task per rule, the costliest rule first."""
    missing = set(missing)
    rules = sorted({r for r, _ in missing}, key=lambda r: RULE_COST[r])
    if by_rule:
        return [Task((r,), cost=-RULE_COST[r]) for r in rules]
    entry = {a: registry.algorithm(a) for a in algorithms}
    tasks = []
    for r in rules:
        algos = [a for a in algorithms if (r, a) in missing]
        builder: dict[str, str] = {}  # share -> the first of its units, which builds it
        for a in algos:
            if entry[a].shares:
                builder.setdefault(entry[a].shares, a)
        for a in algos:
            share = entry[a].shares
            first = builder.get(share) if share else None
            cost = entry[a].cost
            if first == a:  # the builder: the work that waits for it counts with it
                cost += sum(entry[b].cost for b in algos if b != a and entry[b].shares == share)
            tasks.append(Task((r, a), after=None if first in (None, a) else (r, first), cost=cost))
    order = {t.key: i for i, t in enumerate(tasks)}
    return sorted(tasks, key=lambda t: (-t.cost, RULE_COST[t.key[0]], order[t.key]))


def jobs_for(run: RunConfig, n_tasks: int) -> int:
    """How many workers compute ``n_tasks`` tasks: ``eval.jobs``, or under "auto" this process's
    share of the cores (:func:`uavswarm.threads.current`, after the run's thread policy is
    applied); never more than there are tasks."""
    jobs = run.eval.jobs
    n = threads.current() if jobs == "auto" else jobs
    return max(1, min(n, n_tasks))


def _worker_run(run: RunConfig, jobs: int) -> RunConfig:
    if run.threads == "auto":  # each worker registers and takes its share
        return run
    return dataclasses.replace(run, threads=max(1, run.threads // jobs))  # threads=n: split among them


def _task(compute: Callable, run: RunConfig, key: tuple) -> None:
    """One task in a worker: the run's thread policy while it works (under "auto" the worker counts
    among the live processes), none while it idles (the busy one takes the cores)."""
    from uavswarm.workflows import prepare

    prepare(run)
    try:
        compute(run, *key)
    finally:
        threads.leave()


def evaluate_units(
    run: RunConfig,
    outs: Sequence,
    algorithms: Sequence[str],
    compute: Callable,
    log,
    by_rule: bool = False,
) -> None:
    """The units of ``algorithms`` under ``run.eval.rules`` still missing in any of the output
    folders ``outs`` (:class:`~uavswarm.workflows.outputs.RunOutputs`, opened by the caller
    first), in :func:`jobs_for` worker processes, each task (:func:`tasks_for`) by
    ``compute(run, rule, algorithm)`` (``by_rule``: ``compute(run, rule)``), a module-level
    function that keeps its units there; nothing when the workers would be one (the caller's own
    loop computes them). The units the workers make are marked as this run's
    (``RunOutputs.fresh``). Raises, naming the unit, when a task fails."""
    missing = [(r, a) for r in run.eval.rules for a in algorithms if not all(o.has_unit(r, a) for o in outs)]
    tasks = tasks_for(missing, algorithms, by_rule)
    jobs = jobs_for(run, len(tasks))
    if jobs <= 1:
        return
    for o in outs:
        o.fresh = {(r, a) for r in run.eval.rules for a in algorithms if not o.has_unit(r, a)}
    wrun = _worker_run(run, jobs)
    what = f"rules {[t.key[0] for t in tasks]}" if by_rule else f"{len(tasks)} units"
    log(
        f"[eval] {what} in {jobs} worker processes (eval.jobs={run.eval.jobs}; "
        + ("each its share of the cores" if run.threads == "auto" else f"{wrun.threads} thread(s) each")
        + "); each keeps its units as it finishes them"
    )
    ctx = multiprocessing.get_context("spawn")  # not fork: torch's thread pool does not survive it
    waiting, running, done, failed = list(tasks), {}, set(), {}
    with (
        threads.standing_aside(),
        ProcessPoolExecutor(jobs, mp_context=ctx) as pool,
    ):
        while running or (waiting and not failed):
            if not failed:  # after a failure, the running ones finish and keep their units
                for t in [t for t in waiting if t.after is None or t.after in done][: jobs - len(running)]:
                    waiting.remove(t)
                    running[pool.submit(_task, compute, wrun, t.key)] = t
            if not running:  # a task waits for one that cannot come: a bug in tasks_for, not the user's
                raise RuntimeError(f"no task can start: {[t.describe() for t in waiting]} wait for unfinished ones")
            finished, _ = wait(running, return_when=FIRST_COMPLETED)
            for f in finished:
                t = running.pop(f)
                if f.exception() is None:
                    done.add(t.key)
                else:
                    failed[t] = f.exception()
    if failed:
        task = min(failed, key=tasks.index)  # the first in the order of the work
        raise RuntimeError(
            f"evaluating {task.describe()} in a worker process failed: {failed[task]!r}; the units finished so far "
            "are kept, and a rerun of the same command continues from them"
        ) from failed[task]
