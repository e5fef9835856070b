"""An evaluation's rules side by side, in worker processes (``eval.jobs``).

The rules of ``python evaluate.py`` share nothing but their output folder: each rule has its own
test set, data sets, models and policies. So ``eval.jobs`` worker processes take one rule each
at a time (the costliest first), and each computes that rule's (rule, algorithm) units and keeps
them in the folder as it finishes them (:class:`uavswarm.workflows.outputs.RunOutputs`), exactly
as the sequential loop keeps them. The parent then runs that loop as usual: it finds every unit
kept and writes the tables, samples and figures from them, so the outputs are the sequential
run's, in the same order (to the rounding a thread count changes: torch's reductions).

Why processes: torch's small batched kernels use a second thread poorly (measured here on 2
cores: the exhaustive teacher 1.29x and the GA 1.11x faster on two threads than on one), while
two one-thread processes run 1.55x and 1.6x the two-thread rate. Under ``threads=auto`` each
worker takes its share of the cores while it works (:mod:`uavswarm.threads`; the parent stands
aside while it waits, a worker between its rules too), so a worker left alone takes both; under
``threads=n`` the workers split n threads.

A worker that fails stops the evaluation after the running ones finish: every unit finished by
then is kept, and a rerun continues from them (``eval.resume``).
"""

from __future__ import annotations

import dataclasses
import multiprocessing
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_EXCEPTION, ProcessPoolExecutor, wait

from uavswarm import threads
from uavswarm.workflows.config import RunConfig

__all__ = ["jobs_for", "evaluate_rules", "RULE_COST"]

#: the rules from the costliest: rule 3's continuous closest approach and its repair, then rule
#: 2's repair (``timing.csv`` of ``python evaluate.py radio=released``: 312 s, 252 s and 160 s)
RULE_COST = {3: 0, 2: 1, 1: 2}


def jobs_for(run: RunConfig, rules: Sequence[int]) -> int:
    """How many workers evaluate ``rules`` (the rules left to compute): ``eval.jobs``, or under
    "auto" as many as there are rules, at most this process's share of the cores
    (:func:`uavswarm.threads.current`, after the run's thread policy is applied)."""
    jobs = run.eval.jobs
    n = threads.current() if jobs == "auto" else jobs
    return max(1, min(n, len(rules)))


def _worker_run(run: RunConfig, jobs: int) -> RunConfig:
    if run.threads == "auto":  # each worker registers and takes its share
        return run
    return dataclasses.replace(run, threads=max(1, run.threads // jobs))  # threads=n: split among them


def _task(compute: Callable[[RunConfig, int], None], run: RunConfig, rule: int) -> None:
    """One rule in a worker: the run's thread policy while it works (under "auto" the worker counts
    among the live processes), none while it idles (the busy one takes the cores)."""
    from uavswarm.workflows import prepare

    prepare(run)
    try:
        compute(run, rule)
    finally:
        threads.leave()


def evaluate_rules(
    run: RunConfig, outs: Sequence, algorithms: Sequence[str], compute: Callable[[RunConfig, int], None], log
) -> None:
    """The rules of ``run.eval.rules`` with a unit of ``algorithms`` still missing in any of the
    output folders ``outs`` (:class:`~uavswarm.workflows.outputs.RunOutputs`, opened by the caller
    first), each by ``compute(run, rule)`` (a module-level function that keeps its units there) in
    :func:`jobs_for` worker processes; nothing when that is one (the caller's own loop computes
    them). The units the workers make are marked as this run's (``RunOutputs.fresh``). Raises,
    naming the rule, when a worker fails."""
    rules = [r for r in run.eval.rules if not all(o.has_unit(r, a) for o in outs for a in algorithms)]
    jobs = jobs_for(run, rules)
    if jobs <= 1:
        return
    for o in outs:
        o.fresh = {(r, a) for r in rules for a in algorithms if not o.has_unit(r, a)}
    order = sorted(rules, key=lambda r: RULE_COST[r])
    wrun = _worker_run(run, jobs)
    log(
        f"[eval] rules {list(order)} in {jobs} worker processes (eval.jobs={run.eval.jobs}; "
        + ("each its share of the cores" if run.threads == "auto" else f"{wrun.threads} thread(s) each")
        + "); each keeps its units as it finishes them"
    )
    ctx = multiprocessing.get_context("spawn")  # not fork: torch's thread pool does not survive it
    with (
        threads.standing_aside(),
        ProcessPoolExecutor(jobs, mp_context=ctx) as pool,
    ):
        futures = {pool.submit(_task, compute, wrun, rule): rule for rule in order}
        done, pending = wait(futures, return_when=FIRST_EXCEPTION)
        if any(f.exception() is not None for f in done):
            for f in pending:
                f.cancel()
            wait([f for f in pending if not f.cancelled()])  # the running ones finish and keep their units
            failed = [f for f in futures if not f.cancelled() and f.exception() is not None]  # in the rules' order
            rule, exc = futures[failed[0]], failed[0].exception()
            raise RuntimeError(
                f"evaluating rule {rule} in a worker process failed: {exc!r}; the units finished so far are kept, "
                "and a rerun of the same command continues from them"
            ) from exc
