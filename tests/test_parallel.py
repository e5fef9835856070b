"""eval.jobs' order of work (uavswarm.workflows.parallel.tasks_for): units that share an artefact
wait for the first of them, the work goes costliest first, and nothing waits for a unit that is
not coming. The outputs themselves are compared with the sequential run's in test_entry_points."""

from uavswarm.workflows import registry
from uavswarm.workflows.parallel import Task, tasks_for

ROWS = registry.DEFAULT_ROWS


def _schedule(tasks: list[Task], cost: dict, jobs: int = 2) -> float:
    """The wall time of ``tasks`` on ``jobs`` workers that take the first ready task when free."""
    clock, free, ends, done, waiting = 0.0, list(range(jobs)), [], set(), list(tasks)
    while waiting or ends:
        for t in [t for t in waiting if t.after is None or t.after in done][: len(free)]:
            waiting.remove(t)
            ends.append((clock + cost[t.key], free.pop(), t.key))
        ends.sort()
        clock, worker, key = ends.pop(0)
        free.append(worker)
        done.add(key)
    return clock


def test_units_that_share_an_artefact_wait_for_the_first_of_them():
    missing = [(r, a) for r in (1, 2, 3) for a in ROWS]
    tasks = tasks_for(missing, ROWS)
    assert sorted(t.key for t in tasks) == sorted(missing)  # each unit once
    after = {t.key: t.after for t in tasks}
    for r in (1, 2, 3):
        assert after[(r, "knn")] is None and after[(r, "rf")] == after[(r, "xgb")] == (r, "knn")
        assert after[(r, "knn_cont")] is None and after[(r, "rf_cont")] == after[(r, "xgb_cont")] == (r, "knn_cont")
        assert after[(r, "best")] is None and after[(r, "waypoints")] == (r, "best")
        for a in ("ga", "cmaes", "exhaustive", "ppo", "random"):
            assert after[(r, a)] is None
    # the discrete data set's builder carries its followers' cost: the costliest work, rule 3 first
    cost = {a: registry.algorithm(a).cost for a in ROWS}
    assert tasks[0] == Task((3, "knn"), None, cost["knn"] + cost["rf"] + cost["xgb"])
    assert [t.key for t in tasks[:3]] == [(3, "knn"), (2, "knn"), (1, "knn")]
    position = {t.key: i for i, t in enumerate(tasks)}
    assert all(position[t.after] < position[t.key] for t in tasks if t.after)  # a follower after its builder


def test_a_kept_builder_leaves_the_next_unit_to_build():
    """Where KNN's unit is kept (its data set built by the earlier run), RF builds, XGBoost waits for
    it; with KNN absent from eval.algorithms likewise; a share of one unit waits for nothing."""
    for missing, algos in (
        ([(2, "rf"), (2, "xgb"), (2, "waypoints")], ROWS),
        ([(2, "rf"), (2, "xgb"), (2, "waypoints")], ("rf", "xgb", "waypoints")),
    ):
        after = {t.key: t.after for t in tasks_for(missing, algos)}
        assert after == {(2, "rf"): None, (2, "xgb"): (2, "rf"), (2, "waypoints"): None}


def test_whole_rules_go_costliest_first():
    missing = [(r, a) for r in (1, 2, 3) for a in ("ga", "cmaes")]
    assert [t.key for t in tasks_for(missing, ("ga", "cmaes"), by_rule=True)] == [(3,), (2,), (1,)]
    assert [t.key for t in tasks_for([(1, "ga"), (2, "ga")], ("ga",), by_rule=True)] == [(2,), (1,)]


def test_units_on_two_workers_beat_whole_rules_on_the_measured_costs():
    """With the units' costs of ``radio=released`` (the registry's hints, by rule scaled as that
    run's rule totals: 230, 480 and 560 s), units finish within 3 % of half the total, where whole
    rules cannot beat rule 2 plus rule 1 on one worker."""
    scale = {1: 230 / 560, 2: 480 / 560, 3: 1.0}
    cost = {(r, a): registry.algorithm(a).cost * scale[r] for r in (1, 2, 3) for a in ROWS}
    total = sum(cost.values())
    units = _schedule(tasks_for(list(cost), ROWS), cost)
    assert units <= 1.03 * total / 2
    rule_cost = {(r,): sum(v for (rr, _), v in cost.items() if rr == r) for r in (1, 2, 3)}
    rules = _schedule(tasks_for(list(cost), ROWS, by_rule=True), rule_cost)
    assert rules >= rule_cost[(2,)] + rule_cost[(1,)] - 1e-9 and units < 0.95 * rules
