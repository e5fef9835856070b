"""The closed loop's safety layer (uavswarm.physics.geometry.safety): random and adversarial
actions never break rules 2-3 by an independent float64 check written here, over 10,000
episodes per case, in the plane and in 3-D; every step stays inside the speed limit and the
moving cell, and every epoch ends in its target cell."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from uavswarm.learning.env import EnvConfig, SwarmEnvCore
from uavswarm.physics.geometry import Cell, GeometryConfig
from uavswarm.physics.geometry.safety import check_moving_cell, moving_cell, reference_finals, safe_step
from uavswarm.problems.worlds import WorldConfig

WORLD_3D = WorldConfig(
    label="s3d", n_uavs=8, jammers=[[0.0, 170.0, 500.0, 500.0, 10.0, 30.0]], altitude_m=[30.0, 120.0]
)


def _actions(core, kind: str, gen: torch.Generator) -> torch.Tensor:
    """Random actions, or adversarial ones: every UAV steered at the swarm's centroid, at one fixed
    point at full speed, or at its neighbour's position (pairs that swap)."""
    g, e, pos = core.geometry, core.num_envs, core.pos
    if kind == "random":
        return torch.rand(e, core.num_actions, generator=gen) * 2 - 1
    if kind == "centroid":
        goal = pos.mean(1, keepdim=True)
    elif kind == "point":
        goal = torch.tensor([g.start_cell.x_max, g.start_cell.y_max / 2] + ([40.0] if core.dims == 3 else []))
    else:  # "swap"
        goal = pos.roll(1, 1)
    return ((goal - pos) / g.max_step_m * 3.0).clamp(-1.0, 1.0).reshape(e, -1)


def _independent_violations(traj: np.ndarray, rule: int, sep: float) -> np.ndarray:
    """Per episode, whether a pair breaks the rule over one epoch's trajectory [E, T, N, D]
    (float64): rule 2 at the epoch's end, rule 3 at each step's continuous closest approach; the
    project's tolerance, 1e-6 of the separation."""
    i, j = np.triu_indices(traj.shape[2], 1)
    r = traj[:, :, j] - traj[:, :, i]
    if rule == 2:
        d = np.linalg.norm(r[:, -1], axis=-1)
    else:
        r0, v = r[:, :-1], r[:, 1:] - r[:, :-1]
        s = np.clip(-(r0 * v).sum(-1) / np.maximum((v * v).sum(-1), 1e-300), 0.0, 1.0)
        d = np.linalg.norm(r0 + s[..., None] * v, axis=-1)
    return (d < sep * (1 - 1e-6)).reshape(len(traj), -1).any(-1)


@pytest.mark.parametrize("world", [None, WORLD_3D], ids=["paper", "3d"])
@pytest.mark.parametrize("rule", [2, 3])
def test_no_action_breaks_the_rule_over_10000_episodes(world, rule):
    epochs, total = 2, 0
    for k, kind in enumerate(("random", "centroid", "point", "swap")):
        core = SwarmEnvCore(
            EnvConfig(
                num_envs=2500,
                mode="timeslot",
                rule=rule,
                world=world,
                safety_layer=True,
                epochs_per_episode=epochs,
                seed=k,
            )
        )
        g, gen = core.geometry, torch.Generator().manual_seed(100 + k)
        traj, failed = [core.pos.double().clone()], torch.zeros(core.num_envs, dtype=torch.bool)
        for _ in range(core.max_episode_length):
            *_, info = core.step(_actions(core, kind, gen))
            failed |= info["violation"]
            traj.append(core.pos.double().clone())
        traj = torch.stack(traj, 1).numpy()
        steps = np.linalg.norm(np.diff(traj, axis=1), axis=-1)
        assert steps.max() <= g.max_step_m * (1 + 1e-6), kind
        per = core.steps_per_epoch
        for ep in range(epochs):
            seg = traj[:, ep * per : (ep + 1) * per + 1]
            assert not _independent_violations(seg, rule, core.radio.min_separation_m).any(), (kind, ep)
            assert seg[:, -1, :, 0].min() >= g.target_cell.x_min + ep * g.corridor_shift_m - 1e-4, (kind, ep)
            if core.dims == 3:
                assert seg[..., 2].min() >= g.altitude_m[0] - 1e-4 and seg[..., 2].max() <= g.altitude_m[1] + 1e-4
        assert not bool(failed.any()), kind  # the environment's own check agrees: no epoch fails
        total += core.num_envs
    assert total == 10_000


def test_the_adversarial_actions_do_break_the_rule_without_the_layer():
    """The test above can fail: without the layer the same adversaries collide (and fall short
    of the target)."""
    for kind in ("centroid", "point"):
        core = SwarmEnvCore(EnvConfig(num_envs=500, mode="timeslot", rule=3, seed=1))
        gen, failed = torch.Generator().manual_seed(0), torch.zeros(500, dtype=torch.bool)
        for _ in range(core.max_episode_length):
            *_, info = core.step(_actions(core, kind, gen))
            failed |= info["violation"]
        assert failed.float().mean() > 0.9, kind


def test_rule_3_a_safe_step_passes_unchanged_and_a_crossing_is_corrected():
    g = GeometryConfig()
    old = torch.tensor([[[10.0, 10.0], [10.0, 50.0], [50.0, 10.0], [50.0, 50.0]]])
    low, high = moving_cell(g, torch.tensor([1]), torch.tensor([0.0]))
    assert low.tolist() == [[12.0, 0.0]] and high.tolist() == [[72.0, 60.0]]
    wanted = old + torch.tensor([20.0, 3.0])  # a translation inside the speed limit and the cell
    out = safe_step(old, wanted, 3, low, high, g.max_step_m, 20.0)
    assert torch.equal(out.positions, wanted) and out.kept.eq(1).all()
    # UAVs 0 and 2 (40 m apart on y = 10) swap places: their paths cross
    swap = old.clone()
    swap[0, 0], swap[0, 2] = torch.tensor([50.0, 10.0]), torch.tensor([13.0, 10.0])
    out = safe_step(old, swap, 3, low, high, g.max_step_m, 20.0)
    p = out.positions[0].double()
    assert torch.linalg.vector_norm(p - old[0].double(), dim=-1).max() <= g.max_step_m
    assert (p[:, 0] >= 12.0).all() and (p[:, 0] <= 72.0).all()
    r0, v = old[0, 2].double() - old[0, 0].double(), (p[2] - p[0]) - (old[0, 2].double() - old[0, 0].double())
    s = float((-(r0 @ v) / (v @ v).clamp_min(1e-12)).clamp(0, 1))
    assert torch.linalg.vector_norm(r0 + s * v) >= 20.0  # the pair's continuous closest approach
    # the fallback is the smallest translation into the next cell: its back edge moved past UAVs 0 and 1 by 2 m
    assert torch.allclose(out.fallback - old, torch.tensor([2.0, 0.0]).expand(1, 4, 2))


def test_rule_2_lets_pairs_pass_mid_epoch_and_parts_them_at_its_end():
    """Rule 2 asks for 20 m at the epoch's end only: mid-epoch a crossing passes as wanted, inside
    the reach of the reference finals (the start formation moved into the target cell); at the end
    two UAVs wanting one point are parted inside the target cell."""
    g = GeometryConfig()
    old = torch.tensor([[[10.0, 10.0], [10.0, 50.0], [50.0, 10.0], [50.0, 50.0]]])
    ref = reference_finals(g, old)
    assert torch.equal(ref, old + torch.tensor([60.0, 0.0]))
    corridor = (torch.tensor([[0.0, 0.0]]), torch.tensor([[120.0, 60.0]]))
    swap = old.clone()
    swap[0, 0], swap[0, 2] = torch.tensor([50.0, 10.0]), torch.tensor([13.0, 10.0])
    out = safe_step(old, swap, 2, *corridor, g.max_step_m, 20.0, reference=ref, remaining=torch.tensor([4]))
    assert torch.equal(out.positions, swap)  # four steps left: nothing to correct
    start = torch.tensor([[[70.0, 10.0], [70.0, 40.0], [100.0, 10.0], [100.0, 50.0]]])
    near = torch.tensor([[[85.0, 25.0], [85.0, 25.0], [100.0, 10.0], [100.0, 50.0]]])  # 0 and 1 on one point
    target = (torch.tensor([[60.0, 0.0]]), torch.tensor([[120.0, 60.0]]))
    ref = start.clone()  # a separated reference formation in the target cell, within one step
    out = safe_step(start, near, 2, *target, g.max_step_m, 20.0, reference=ref, remaining=torch.tensor([0]))
    p = out.positions[0].double()
    assert (torch.cdist(p, p) + torch.eye(4) * 1e3).min() >= 20.0
    assert (p[:, 0] >= 60.0).all() and (p[:, 0] <= 120.0).all()
    assert torch.linalg.vector_norm(p - start[0].double(), dim=-1).max() <= g.max_step_m


@pytest.mark.parametrize("rule", [2, 3])
def test_a_pair_a_little_inside_the_boundary_loses_only_its_shortfall(rule):
    """A plan's pair that ends 19.9 m apart (as an imitating policy's, a little inside 20 m) is
    pushed apart along its axis by the shortfall to the projection's separation, 20 (1 + 1e-4 +
    1e-3) = 20.022 m: 0.061 m each, and nothing is backtracked (kept stays 1). Pushed to the
    checked 20.002 m itself, float32 rounding leaves such pairs micrometres short, and the
    backtracking alone halves both UAVs' moves: metres."""
    from uavswarm.physics.geometry.safety import PROJECTION_MARGIN, SAFETY_MARGIN

    g = GeometryConfig()
    if rule == 3:  # the epoch's first step
        old = torch.tensor([[[10.0, 10.0], [10.0, 50.0], [50.0, 10.0], [50.0, 50.0]]])
        low, high = moving_cell(g, torch.tensor([1]), torch.tensor([0.0]))
        kw = {}
    else:  # the epoch's last step, into the target cell, a separated reference formation 20 m on
        old = torch.tensor([[[50.0, 10.0], [50.0, 50.0], [90.0, 10.0], [90.0, 50.0]]])
        low, high = torch.tensor([[60.0, 0.0]]), torch.tensor([[120.0, 60.0]])
        kw = {"reference": old + torch.tensor([20.0, 0.0]), "remaining": torch.tensor([0])}
    wanted = old + torch.tensor([12.0, 0.0])  # the whole swarm one step along the corridor ...
    wanted[0, 2, 0] = wanted[0, 0, 0] + 19.9  # ... UAV 2 closing on UAV 0 from 40 m to 19.9 m
    out = safe_step(old, wanted, rule, low, high, g.max_step_m, 20.0, **kw)
    push = 20.0 * (1 + SAFETY_MARGIN + PROJECTION_MARGIN)
    assert abs(push - 20.022) < 1e-9 and out.kept.eq(1).all()
    moved = (out.positions - wanted)[0].double()
    assert torch.allclose(moved[0], torch.tensor([-(push - 19.9) / 2, 0.0], dtype=torch.float64), atol=1e-4)
    assert torch.allclose(moved[2], torch.tensor([(push - 19.9) / 2, 0.0], dtype=torch.float64), atol=1e-4)
    assert torch.equal(out.positions[0, [1, 3]], wanted[0, [1, 3]])  # the others as wanted, bit for bit
    alone = safe_step(old, wanted, rule, low, high, g.max_step_m, 20.0, project=False, **kw)
    assert alone.kept[0, [0, 2]].lt(1).all()  # the backtracking alone takes back part of both moves
    lost = torch.linalg.vector_norm(alone.positions - wanted, dim=-1)[0, [0, 2]]
    assert (lost > 2.0).all()  # (4-14 m here: halving a move toward the fallback, against 0.061 m)


def test_rule_1_keeps_only_the_speed_limit_and_the_reach():
    g = GeometryConfig()
    old = torch.tensor([[[10.0, 10.0], [10.0, 30.0]]])
    ref = reference_finals(g, old)
    corridor = (torch.tensor([[0.0, 0.0]]), torch.tensor([[120.0, 60.0]]))
    # a swarm that hovers one step before the end is dragged within reach of the target: 44.6 m of its 60 m
    out = safe_step(
        old + 15.4, old + 15.4, 1, *corridor, g.max_step_m, 20.0, reference=ref, remaining=torch.tensor([1])
    )
    assert torch.linalg.vector_norm(out.positions - ref, dim=-1).max() <= g.max_step_m * (1 + 1e-6)
    near = torch.tensor([[[70.0, 10.0], [71.0, 10.0]]])
    ref = torch.tensor([[[90.0, 10.0], [90.0, 30.0]]])
    target = (torch.tensor([[60.0, 0.0]]), torch.tensor([[120.0, 60.0]]))
    out = safe_step(near, near, 1, *target, g.max_step_m, 20.0, reference=ref, remaining=torch.tensor([0]))
    assert torch.equal(out.positions, near)  # the end: anywhere in the target cell; a pair 1 m apart is no violation
    with pytest.raises(ValueError, match="pass reference"):
        safe_step(near, near, 2, *corridor, g.max_step_m, 20.0)


def test_the_moving_cell_needs_a_target_cell_that_is_the_start_cell_moved():
    check_moving_cell(GeometryConfig())
    check_moving_cell(WORLD_3D.geometry())
    odd = GeometryConfig(target_cell=Cell(60.0, 100.0, 0.0, 60.0))
    with pytest.raises(ValueError, match="start cell moved by corridor_shift_m"):
        check_moving_cell(odd)
    with pytest.raises(ValueError, match="start cell moved by corridor_shift_m"):
        EnvConfig(mode="timeslot", safety_layer=True, geometry=odd)
    EnvConfig(mode="timeslot", safety_layer=False, geometry=odd)  # no layer: no envelope to check
    shifted = dataclasses.replace(GeometryConfig(), corridor_shift_m=50.0)
    with pytest.raises(ValueError, match="corridor_shift_m"):
        check_moving_cell(shifted)


def test_the_layer_keeps_the_closed_loop_inside_it_and_rewards_as_before():
    """With the layer a safe action is scored as without it: a formation translated 12 m per
    timeslot is unchanged by the layer, so its rewards are the same."""
    kw = dict(num_envs=16, mode="timeslot", rule=3, epochs_per_episode=2, seed=2)
    plain, safe = SwarmEnvCore(EnvConfig(**kw)), SwarmEnvCore(EnvConfig(**kw, safety_layer=True))
    forward = torch.zeros(16, plain.num_actions)
    forward[:, 0::2] = 12.0 / 44.6
    for _ in range(plain.max_episode_length):
        r0, *_ = plain.step(forward)
        r1, *_ = safe.step(forward)
        assert torch.equal(r0, r1) and torch.equal(plain.pos, safe.pos)
