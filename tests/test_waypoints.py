"""algo=waypoints: the best plan's straight paths, then every timeslot's positions searched."""

import pytest
import torch

from uavswarm import RadioConfig
from uavswarm.physics.geometry import check_collisions
from uavswarm.planners.exhaustive import relabellings
from uavswarm.problems.epoch import EpochProblem, score_finals, score_flown
from uavswarm.problems.inputs import default_test_inputs_path, load_paper_test_inputs
from uavswarm.workflows.algorithms.waypoints import Params, with_waypoints
from uavswarm.workflows.envs import compose


def _scenes_twice(rule):
    """Three of the authors' scenes, each also with its UAVs numbered backwards: six rows."""
    starts, jam = load_paper_test_inputs(default_test_inputs_path())
    starts, jam = starts[:3], jam[:3]
    starts = torch.cat([starts, starts.flip(1)])
    return EpochProblem(starts, torch.cat([jam, jam]), rule, RadioConfig.preset("released"))


@pytest.mark.parametrize("rule", [2, 3])
def test_waypoints_never_fall_below_the_straight_paths_and_keep_every_limit(rule):
    """From the formation plan's finals: scene by scene at least the straight paths' F (as the
    scorer ranks them), higher on average; every flown path keeps the speed limit, ends in the
    target cell and keeps the rule by an independent float64 check; a scene's two numberings get
    the same paths, renumbered."""
    from uavswarm.physics.geometry import keep_formation

    run = compose("radio=released", "algo=waypoints", "algo.budget=300", "algo.by_rule.rule3.budget=300")
    prob = _scenes_twice(rule)
    finals = keep_formation(prob.starts, prob.target_cell, prob.geometry.corridor_shift_m)
    plan = with_waypoints(run, prob, finals, 0.0)
    traj = plan.trajectory
    assert traj.shape == (6, 6, 4, 2) and torch.equal(plan.finals, traj[:, -1])
    straight = score_finals(prob, finals)
    flown = score_flown(prob, traj)
    assert bool(flown.feasible.all())
    key, base = flown.rank_key().double(), straight.rank_key().double()
    assert bool((key >= base - 1e-5 * base.abs()).all())
    assert float(flown.fitness.double().mean()) > float(straight.fitness.double().mean())
    t64 = traj.double()
    steps = (t64[:, 1:] - t64[:, :-1]).norm(dim=-1)
    assert float(steps.max()) <= prob.geometry.max_step_m * (1 + 1e-6)
    assert bool(prob.target_cell.contains(t64[:, -1], atol=1e-3).all())
    assert torch.equal(t64[:, 0], prob.starts.double())
    if rule == 3:
        assert not bool(check_collisions(t64, 3, continuous=True).violated.any())
    else:
        fin = t64[:, -1]
        d = torch.cdist(fin, fin) + torch.eye(4, dtype=torch.float64) * 1e9
        assert float(d.min()) >= 20.0 - 1e-4
    _, _, rep_of = relabellings(prob)
    assert torch.equal(rep_of[:3], rep_of[3:])
    assert torch.equal(traj[3:], traj[:3].flip(2))  # numbered backwards: the same paths, backwards


def test_waypoints_settings_are_checked_by_name():
    assert Params().cmaes_config(3).budget == 10000 and Params().cmaes_config(1).budget == 2500
    assert [Params().cmaes_config(r).sigma0 for r in (1, 2, 3)] == [0.05, 0.01, 0.01]
    with pytest.raises(ValueError, match="by_rule: keys are"):
        Params(by_rule={"rule4": {"budget": 10}})
    with pytest.raises(ValueError, match=r"by_rule.rule2: unknown setting\(s\) \['steps'\]"):
        Params(by_rule={"rule2": {"steps": 10}})
    with pytest.raises(ValueError, match="budget"):
        Params(budget=0)
