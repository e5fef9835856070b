"""The per-agent task (EnvConfig.mode="agents"): every UAV an agent, observations [E, N, obs]
whose size does not depend on N, decentralised (an agent sees its K nearest UAVs and nothing
else, but through the radio), equivariant under permutations of the UAVs, values checked against
a scene computed by hand with the plain-Python reference kernel."""

from __future__ import annotations

import math

import pytest
import torch

from benchmarks import reference
from uavswarm.learning.env import EnvConfig, SwarmEnvCore
from uavswarm.learning.env.agents import NEIGHBOUR_SCALE_M, agent_obs_dim
from uavswarm.physics.antenna import OmniPattern
from uavswarm.physics.radio import RadioConfig
from uavswarm.problems.worlds import WorldConfig

ISOTROPIC = RadioConfig(jammer_antenna=OmniPattern(0.0))
W8 = WorldConfig(n_uavs=8)
W3D = WorldConfig(label="s3d", n_uavs=8, jammers=[[0.0, 170.0, 500.0, 500.0, 10.0, 30.0]], altitude_m=[30.0, 120.0])


def _core(world=W8, **kw) -> SwarmEnvCore:
    return SwarmEnvCore(EnvConfig(**{"num_envs": 6, "mode": "agents", "world": world, "rule": 3, "seed": 1, **kw}))


def _state(core, pos):
    """Put the swarm at ``pos`` [E, N, D] (starts and positions), nulls as the scenes point them."""
    core.set_scenes(pos, core.jammer.clone(), None if core.jammer_path is None else core.jammer_path.clone())


def test_the_observation_s_size_does_not_depend_on_the_swarm_s():
    dims = {n: _core(WorldConfig(n_uavs=n)).observations()["policy"].shape[-1] for n in (3, 4, 8)}
    assert set(dims.values()) == {agent_obs_dim(2, 1, 4, "position")} == {2 + 4 + 4 + 4 * 5}
    in_3d = {n: _core(WorldConfig(n_uavs=n, altitude_m=[30.0, 120.0])).observations()["policy"] for n in (8, 16, 24)}
    assert {o.shape[-1] for o in in_3d.values()} == {3 + 4 + 6 + 4 * 6} and in_3d[24].shape[1] == 24
    core = _core(W3D, neighbours=6)
    assert core.observations()["policy"].shape == (6, 8, 3 + 4 + 6 + 6 * 6)
    bearing = _core(WorldConfig(n_uavs=8, jammers=[[0, 170, 500, 500], [0, 170, -400, -400]]), jammer_obs="bearing")
    assert bearing.observations()["policy"].shape == (6, 8, 2 + 4 + 2 * 2 + 4 * 5)
    assert core.observations()["state"].shape[:2] == (6, 8) and core.action_shape == (8, 3)


@pytest.mark.parametrize("world", [W8, W3D], ids=["plane", "3d"])
def test_a_uav_outside_an_agent_s_k_nearest_does_not_change_its_observation(world):
    """Agent 0 sees its 4 nearest UAVs. Move the UAV farthest from it farther away (it stays outside
    the 4 nearest): with an isotropic jammer agent 0's observation is unchanged, bit for bit; with
    the directional one (aimed at the swarm's centroid) only its radio parts move."""
    for radio, exact in ((ISOTROPIC, True), ("standard", False)):
        core = _core(world, radio=radio, num_envs=1)
        pos = core.pos.clone()
        far = int(torch.linalg.vector_norm(pos[0] - pos[0, 0], dim=-1).argmax())
        before = core.observations()["policy"][0, 0].clone()
        moved = pos.clone()
        moved[0, far, 1] += 25.0 if moved[0, far, 1] < 30 else -25.0 if world.altitude_m else 0.0
        moved[0, far, 0] += 30.0 * (1 if moved[0, far, 0] > moved[0, 0, 0] else -1)
        _state(core, moved)
        order = torch.linalg.vector_norm(moved[0] - moved[0, 0], dim=-1).argsort()
        assert far not in order[1:5].tolist()  # still outside the 4 nearest
        after = core.observations()["policy"][0, 0]
        d = core.dims
        geometric = list(range(d + 1)) + list(range(d + 3 + 1, after.numel()))  # no null, power or capacity
        caps = [d + 4 + 2 * d + k * (d + 3) + c for k in range(4) for c in (d, d + 1)]
        if exact:
            assert torch.equal(before, after)
        else:
            keep = [i for i in geometric if i not in caps]
            assert torch.equal(before[keep], after[keep]) and not torch.equal(before, after)


@pytest.mark.parametrize("position", ["corridor", "target"])
@pytest.mark.parametrize("world", [None, W8, W3D], ids=["paper", "plane", "3d"])
def test_permuting_the_uavs_permutes_the_observations(world, position):
    core = _core(world, num_envs=4, agent_position=position)
    obs = core.observations()
    perm = torch.randperm(core.n, generator=torch.Generator().manual_seed(3))
    pos = core.pos.clone()
    _state(core, pos[:, perm])
    permuted = core.observations()
    torch.testing.assert_close(permuted["policy"], obs["policy"][:, perm], rtol=1e-5, atol=1e-6)
    # the team's reward of one step: the same for the permuted swarm doing the permuted actions
    act = torch.rand(4, *core.action_shape, generator=torch.Generator().manual_seed(4)) * 2 - 1
    twin = _core(world, num_envs=4, agent_position=position)
    _state(twin, pos)
    r_perm, *_ = core.step(act[:, perm])
    r, *_ = twin.step(act)
    torch.testing.assert_close(r_perm, r, rtol=1e-5, atol=1e-6)


def test_one_agent_s_observation_by_hand():
    """The paper's scene: 4 UAVs at the corners of a 40 m square, jammer at (60, 500). Agent 0 at
    (10, 10) observes its position over the corridor, the phase, its null, its jammer power, the
    jammer relative to it, then its 3 neighbours (nearest first, capacities from the reference
    kernel) and one empty slot."""
    core = SwarmEnvCore(EnvConfig(num_envs=1, mode="agents", rule=2, random_starts=False, random_jammer=False))
    o = core.observations()["policy"][0, 0].double()
    pts = [(10.0, 10.0), (10.0, 50.0), (50.0, 10.0), (50.0, 50.0)]
    jam = (60.0, 500.0)
    nulls = [reference.bearing(p, jam) for p in pts]
    cap, *_ = reference.link_metrics(pts, nulls, jam, RadioConfig.preset("standard"))
    null0 = math.radians(nulls[0])
    expect = [10 / 120 * 2 - 1, 10 / 60 * 2 - 1, -1.0, math.cos(null0), math.sin(null0)]
    terms = reference._jammer_terms(pts, [jam], RadioConfig.preset("standard"), True)
    power = reference._interference_dbm(
        terms[0],
        lambda b: reference.uav_gain_db(reference.angle_between(b, nulls[0]), RadioConfig.preset("standard")),
        RadioConfig.preset("standard"),
    )
    expect += [power / 100.0, 50 / 1000, 490 / 1000, 0.0, 0.0]
    for j in (1, 2, 3):  # (10, 50) and (50, 10) are 40 m away (index order on the tie), (50, 50) 56.6 m
        rel = (pts[j][0] - 10.0, pts[j][1] - 10.0)
        expect += [rel[0] / NEIGHBOUR_SCALE_M, rel[1] / NEIGHBOUR_SCALE_M]
        expect += [math.log10(1 + cap[0][j]) / 10, math.log10(1 + cap[j][0]) / 10, 1.0]
    expect += [0.0] * 5
    assert o.tolist() == pytest.approx(expect, rel=2e-5, abs=2e-6)


def test_an_agent_step_is_the_closed_loop_step_of_the_same_displacements():
    kw = dict(num_envs=8, world=W3D, rule=3, seed=2, safety_layer=True)
    agents, central = SwarmEnvCore(EnvConfig(mode="agents", **kw)), SwarmEnvCore(EnvConfig(mode="timeslot", **kw))
    gen = torch.Generator().manual_seed(0)
    for _ in range(agents.max_episode_length):
        act = torch.rand(8, 8, 3, generator=gen) * 2 - 1
        ra, ta, ua, _ = agents.step(act)
        rc, tc, uc, _ = central.step(act.reshape(8, -1))
        assert torch.equal(ra, rc) and torch.equal(ta, tc) and torch.equal(ua, uc)
        assert torch.equal(agents.pos, central.pos)


def test_the_agents_settings_are_checked_by_name():
    with pytest.raises(ValueError, match=r"actions must have shape \(6, 8, 2\)"):
        _core().step(torch.zeros(6, 16))
    with pytest.raises(ValueError, match="neighbours=2 is the per-agent task's"):
        EnvConfig(mode="timeslot", neighbours=2)
    with pytest.raises(ValueError, match="EnvConfig.neighbours must be an int >= 0"):
        EnvConfig(mode="agents", neighbours=-1)
    nulls = _core(control_nulls=True)
    assert nulls.action_shape == (8, 3)
    act = torch.zeros(6, 8, 3)
    act[..., 2] = 0.5  # every null at 90 degrees
    nulls.step(act)
    assert torch.allclose(nulls.nulls, torch.full((6, 8), 90.0))
    assert (
        "neighbours" not in EnvConfig(mode="timeslot").to_dict()
        and EnvConfig(mode="agents").to_dict()["neighbours"] == 4
    )


def test_the_target_position_is_the_target_cell_s_corners_in_metres():
    """``agent_position="target"``: agent 0 at (10, 10) of the paper's scene observes the target
    cell [60, 120] x [0, 60] as its corners' offsets / 100 m, (0.5, -0.1) and (1.1, 0.5); the rest
    of its observation is the corridor variant's."""
    kw = dict(num_envs=1, mode="agents", rule=2, random_starts=False, random_jammer=False)
    corridor = SwarmEnvCore(EnvConfig(**kw)).observations()["policy"][0, 0]
    target = SwarmEnvCore(EnvConfig(**kw, agent_position="target")).observations()["policy"][0, 0]
    assert target.shape[-1] == agent_obs_dim(2, 1, 4, "position", "target") == corridor.shape[-1] + 2
    assert target[:4].tolist() == pytest.approx([0.5, -0.1, 1.1, 0.5], abs=1e-6)
    assert torch.equal(target[4:], corridor[2:])


@pytest.mark.parametrize("world", [None, W3D], ids=["plane", "3d"])
def test_the_target_position_moves_with_the_corridor_each_epoch(world):
    """Over a two-epoch episode the target cell moves by the corridor's shift: each step, an
    agent's offsets are its cell's corners (plus the shift, and in 3-D the altitude band) less its
    position, / 100 m, by an independent float64 computation."""
    core = SwarmEnvCore(
        EnvConfig(num_envs=3, mode="agents", rule=3, world=world, seed=4, epochs_per_episode=2, agent_position="target")
    )
    g, d = core.geometry, core.dims
    lo0, hi0 = (torch.tensor(b, dtype=torch.float64) for b in g.bounds(g.target_cell))
    gen = torch.Generator().manual_seed(5)
    for step in range(core.max_episode_length):
        obs = core.observations()["policy"].double()
        epoch = step // core.steps_per_epoch
        lo, hi = lo0.clone(), hi0.clone()
        lo[0] += epoch * g.corridor_shift_m
        hi[0] += epoch * g.corridor_shift_m
        pos = core.pos.double()
        torch.testing.assert_close(obs[..., :d], (lo - pos) / NEIGHBOUR_SCALE_M, rtol=0, atol=1e-5)
        torch.testing.assert_close(obs[..., d : 2 * d], (hi - pos) / NEIGHBOUR_SCALE_M, rtol=0, atol=1e-5)
        core.step(torch.rand(3, *core.action_shape, generator=gen) * 2 - 1)


def test_the_target_position_reads_the_same_metres_in_a_larger_world():
    """A UAV 30 m before the target cell's low x and 20 m above its low y observes the same offsets
    in the 8-UAV world (85 m cells) and the 16-UAV one (120 m cells) but for the cell's far corner;
    over the corridor its coordinates differ."""
    seen = {}
    for n in (8, 16):
        for mode in ("corridor", "target"):
            core = _core(WorldConfig(n_uavs=n, start_sampler="sequential"), num_envs=1, agent_position=mode)
            g = core.geometry
            pos = core.pos.clone()
            pos[0, 0] = torch.tensor([g.target_cell.x_min - 30.0, g.target_cell.y_min + 20.0])
            _state(core, pos)
            seen[n, mode] = core.observations()["policy"][0, 0, :4]
    assert seen[8, "target"][:2].tolist() == pytest.approx([0.3, -0.2], abs=1e-6)
    assert torch.equal(seen[8, "target"][:2], seen[16, "target"][:2])
    assert seen[16, "target"][2:4].tolist() == pytest.approx([0.3 + 1.2, -0.2 + 1.2], abs=1e-5)
    assert not torch.allclose(seen[8, "corridor"][:2], seen[16, "corridor"][:2])


def test_the_agent_position_is_checked_by_name_and_left_out_of_the_keys_at_its_default():
    with pytest.raises(ValueError, match="agent_position must be one of"):
        EnvConfig(mode="agents", agent_position="gps")
    with pytest.raises(ValueError, match="agent_position='target' is the per-agent task's"):
        EnvConfig(mode="timeslot", agent_position="target")
    assert "agent_position" not in EnvConfig(mode="agents").to_dict()
    assert EnvConfig(mode="agents", agent_position="target").to_dict()["agent_position"] == "target"
