"""Several and moving jammers: the motion models against closed forms, the strongest-jammer nulls
and the summed interference against the per-sample reference, the scorer per timeslot, and the
planners on such problems."""

import json
import math

import pytest
import torch

from benchmarks import reference
from uavswarm.physics.geometry import GeometryConfig, interpolate
from uavswarm.physics.jammers import MOTIONS, ConstantVelocity, Patrol, RandomWalk, Reactive, Static, motion_from_dict
from uavswarm.physics.radio import RadioConfig, link_metrics, nulls_at_strongest, nulls_toward
from uavswarm.planners.scenarios import exhaustive_discrete, solve_epoch
from uavswarm.problems.epoch import EpochProblem, computed_nulls, score_finals

DT = GeometryConfig().timeslot_s  # 2.23 s


# ---------------------------------------------------------------------------------------------
# motion models


def test_the_registry_names_every_motion_model():
    assert list(MOTIONS) == ["static", "constant_velocity", "patrol", "random_walk", "reactive"]
    for name, cls in MOTIONS.items():
        assert motion_from_dict({"model": name}) == cls()
    assert motion_from_dict(None) == Static()


def test_static_and_constant_velocity_paths():
    j0 = torch.tensor([[[10.0, 500.0], [-40.0, 300.0]]], dtype=torch.float64)
    assert torch.equal(Static().path(j0, 6, DT), j0.unsqueeze(1).expand(1, 6, 2, 2))
    three = torch.cat([j0, j0 + 1.0, j0 - 2.0])  # several scenes: each jammer stays at its own start
    assert torch.equal(Static().path(three, 4, DT), three.unsqueeze(1).expand(3, 4, 2, 2))
    p = ConstantVelocity((3.0, -4.0)).path(j0, 6, DT)
    for t in range(6):  # j_t = j_0 + v t dt
        want = j0[0] + torch.tensor([3.0, -4.0], dtype=torch.float64) * t * DT
        assert torch.allclose(p[0, t], want, atol=1e-12)


def test_patrol_follows_its_loop_at_constant_speed():
    # loop start -> start + (150, 0) -> start at 15 m/s: 33.45 m per timeslot
    j0 = torch.tensor([[[20.0, 300.0]]], dtype=torch.float64)
    p = Patrol(((150.0, 0.0),), 15.0).path(j0, 12, DT)
    s = [15.0 * DT * t for t in range(12)]
    for t in range(12):
        u = s[t] % 300.0
        x = u if u <= 150.0 else 300.0 - u  # out along +x, then back
        assert p[0, t, 0, 0].item() == pytest.approx(20.0 + x, abs=1e-9)
        assert p[0, t, 0, 1].item() == pytest.approx(300.0, abs=1e-9)
    # an L-shaped loop: (0,0) -> (30,0) -> (30,40) -> back along the 50 m diagonal; 1 m/s, 10 s per slot
    sq = Patrol(((30.0, 0.0), (30.0, 40.0)), 1.0)
    assert sq.loop_length_m() == pytest.approx(120.0)
    q = sq.path(torch.zeros(1, 1, 2, dtype=torch.float64), 13, 10.0)[0, :, 0]
    want = [
        (0, 0),
        (10, 0),
        (20, 0),
        (30, 0),
        (30, 10),
        (30, 20),
        (30, 30),
        (30, 40),
        (24, 32),
        (18, 24),
        (12, 16),
        (6, 8),
        (0, 0),
    ]
    assert torch.allclose(q, torch.tensor(want, dtype=torch.float64), atol=1e-9)


def test_random_walk_is_reproducible_and_bounded():
    j0 = torch.zeros(200, 3, 2, dtype=torch.float64)
    walk = RandomWalk(sigma_mps=30.0, max_speed_mps=20.0)
    a = walk.path(j0, 6, DT, generator=torch.Generator().manual_seed(1))
    b = walk.path(j0, 6, DT, generator=torch.Generator().manual_seed(1))
    assert torch.equal(a, b)
    step = torch.linalg.vector_norm(a[:, 1:] - a[:, :-1], dim=-1)
    assert float(step.max()) <= 20.0 * DT + 1e-9
    assert float(step.max()) == pytest.approx(20.0 * DT)  # sigma 30 > cap: many steps are capped
    assert torch.equal(a[:, 0], j0)
    with pytest.raises(ValueError, match="random_walk.*generator"):
        walk.path(j0, 6, DT)


def test_random_walk_steps_are_the_drawn_velocities_below_the_cap():
    """Below the speed cap a random walk's steps are its N(0, sigma^2) velocities times the
    timeslot, drawn from the generator (unscaled, in the drawn direction); a one-timeslot path
    is its start."""
    j0 = torch.full((50, 2, 2), 7.0, dtype=torch.float64)
    walk = RandomWalk(sigma_mps=0.5, max_speed_mps=1000.0)
    p = walk.path(j0, 6, DT, generator=torch.Generator().manual_seed(3))
    v = torch.randn(50, 5, 2, 2, generator=torch.Generator().manual_seed(3), dtype=torch.float64) * 0.5
    torch.testing.assert_close(p[:, 1:] - p[:, :-1], v * DT, rtol=0.0, atol=1e-12)
    one = walk.path(j0, 1, DT, generator=torch.Generator().manual_seed(3))
    assert one.shape == (50, 1, 2, 2) and torch.equal(one[:, 0], j0)
    lists = motion_from_dict({"model": "patrol", "waypoints": [[1.0, 0.0], [0.0, 1.0]]})
    assert lists.waypoints == ((1.0, 0.0), (0.0, 1.0))  # lists from YAML become tuples (hashable, frozen)
    # and back: what an artefact stores is plain JSON (nested lists), which reads back to the same model
    stored = lists.to_dict()
    assert stored == {"model": "patrol", **{k: v for k, v in stored.items() if k != "model"}}
    assert stored["waypoints"] == [[1.0, 0.0], [0.0, 1.0]] and json.loads(json.dumps(stored)) == stored
    assert motion_from_dict(stored) == lists


def test_reactive_jammer_closes_on_the_centroid_and_never_passes_it():
    # a swarm hovering with its centroid at (0, 100); the jammer 100 m away at (0, 0), 20 m/s: 44.6 m per slot
    swarm = torch.tensor([[-5.0, 100.0], [5.0, 100.0]], dtype=torch.float64).view(1, 1, 1, 2, 2).expand(1, 1, 6, 2, 2)
    p = Reactive(20.0).path(torch.zeros(1, 1, 2, dtype=torch.float64), 6, DT, swarm=swarm)
    ys = p[0, 0, :, 0, 1].tolist()
    assert ys == pytest.approx([0.0, 44.6, 89.2, 100.0, 100.0, 100.0])
    assert p[0, 0, :, 0, 0].abs().max().item() == 0.0
    # it reacts to each candidate's own centroid of the previous timeslot
    two = torch.stack([swarm[:, 0], swarm[:, 0] * torch.tensor([1.0, -1.0], dtype=torch.float64)], 1)
    q = Reactive(20.0).path(torch.zeros(1, 1, 2, dtype=torch.float64), 6, DT, swarm=two)
    assert q[0, 1, 1, 0, 1].item() == pytest.approx(-44.6)
    with pytest.raises(ValueError, match="reactive.*swarm"):
        Reactive().path(torch.zeros(1, 1, 2), 6, DT)


@pytest.mark.parametrize(
    "bad, match",
    [
        ({"model": "teleport"}, "unknown jammer motion 'teleport'"),
        ({"model": "patrol", "speed": 3}, r"unknown key\(s\) \['speed'\]"),
        ({"model": "patrol", "speed_mps": -1}, "speed_mps: expected a positive number"),
        ({"model": "patrol", "waypoints": []}, "waypoints: expected a non-empty list"),
        ({"model": "patrol", "waypoints": [[0, 0]]}, "zero length"),
        ({"model": "constant_velocity", "velocity_mps": [1, float("nan")]}, "velocity_mps: expected finite"),
        ({"model": "random_walk", "sigma_mps": 0}, "^sigma_mps: expected a positive number, got 0$"),
        ({"model": "random_walk", "max_speed_mps": -2.0}, "^max_speed_mps: expected a positive number, got -2.0$"),
        ({"model": "reactive", "speed_mps": 0.0}, "^speed_mps: expected a positive number, got 0.0$"),
        ({"speed_mps": 3.0}, r"^model: unknown jammer motion None"),
    ],
)
def test_bad_motion_settings_are_refused_by_name(bad, match):
    with pytest.raises(ValueError, match=match):
        motion_from_dict(bad)


# ---------------------------------------------------------------------------------------------
# the kernel with several jammers


def _scene(g, b, n, j, dtype=torch.float64):
    pos = torch.rand(b, n, 2, generator=g, dtype=dtype) * 80.0
    ang = torch.rand(b, j, generator=g, dtype=dtype) * 2 * math.pi
    r = 60.0 + torch.rand(b, j, generator=g, dtype=dtype) * 600.0
    jam = torch.stack([40.0 + r * torch.cos(ang), 40.0 + r * torch.sin(ang)], -1)
    return pos, jam


@pytest.mark.parametrize("preset", ["standard", "released"])
@pytest.mark.parametrize("n, j", [(4, 2), (5, 3), (8, 2)])
def test_strongest_nulls_and_summed_interference_match_the_reference(preset, n, j):
    cfg = RadioConfig.preset(preset)
    g = torch.Generator().manual_seed(10 * n + j)
    pos, jam = _scene(g, 12, n, j)
    nulls = nulls_at_strongest(pos, jam, cfg)
    m = link_metrics(pos, "strongest", jam, cfg, multi_jammer=True)
    for b in range(pos.shape[0]):
        ref_nulls = reference.strongest_nulls(pos[b].tolist(), jam[b].tolist(), cfg)
        for got, want in zip(nulls[b].tolist(), ref_nulls):
            assert reference.angle_between(got, want) < 1e-9
        cap, used, c_avg, c_min, fit = reference.link_metrics(pos[b].tolist(), ref_nulls, jam[b].tolist(), cfg)
        assert m.c_avg[b].item() == pytest.approx(c_avg, rel=1e-9)
        assert m.c_min[b].item() == pytest.approx(c_min, rel=1e-9)
        assert m.fitness[b].item() == pytest.approx(fit, rel=1e-8)
        assert m.used[b].tolist() == used


def test_strongest_null_points_at_the_near_jammer_and_equals_the_jammer_null_with_one():
    pos = torch.tensor([[[0.0, 0.0], [20.0, 0.0], [40.0, 10.0]]], dtype=torch.float64)
    far, near = [30.0, 900.0], [30.0, -80.0]
    jam = torch.tensor([[far, near]], dtype=torch.float64)
    assert torch.allclose(nulls_at_strongest(pos, jam), nulls_toward(pos, jam[:, 1]), atol=1e-9)
    one = jam[:, :1]
    a = link_metrics(pos, "strongest", one, multi_jammer=True)
    b = link_metrics(pos, "jammer", one[:, 0])
    assert torch.equal(a.fitness, b.fitness) and torch.equal(a.capacity, b.capacity)
    with pytest.raises(ValueError, match="ambiguous with several jammers"):
        link_metrics(pos, "jammer", jam, multi_jammer=True)
    with pytest.raises(ValueError, match="nulls_deg must be a tensor of degrees or one of"):
        link_metrics(pos, "loudest", jam, multi_jammer=True)


def test_jammer_order_and_a_rotation_of_the_scene_change_nothing():
    g = torch.Generator().manual_seed(3)
    pos, jam = _scene(g, 20, 6, 3)
    base = link_metrics(pos, "strongest", jam, multi_jammer=True)
    perm = link_metrics(pos, "strongest", jam[:, [2, 0, 1]], multi_jammer=True)
    assert torch.allclose(base.fitness, perm.fitness, rtol=1e-12)
    a = 0.7
    rot = torch.tensor([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]], dtype=torch.float64)
    turned = link_metrics(pos @ rot.T, "strongest", jam @ rot.T, multi_jammer=True)
    assert torch.allclose(base.fitness, turned.fitness, rtol=1e-9)
    assert torch.equal(base.used, turned.used)


# ---------------------------------------------------------------------------------------------
# the scorer: jammers where they are at each timeslot


def _problem(motion=None, jammer=None, n=4, s=6, rule=2, path=None, seed=0):
    g = torch.Generator().manual_seed(seed)
    geo = GeometryConfig()
    starts = geo.start_cell.sample_separated(s, n, 20.0, generator=g, dtype=torch.float64)
    if jammer is None:
        jammer = torch.stack(
            [torch.rand(s, generator=g, dtype=torch.float64) * 120.0, torch.full((s,), 500.0, dtype=torch.float64)], -1
        )
    return EpochProblem(starts, jammer, rule, geometry=geo, jammer_motion=motion, jammer_path=path)


def test_one_static_jammer_scores_the_same_in_every_form():
    p = _problem()
    finals = p.target_cell.sample(p.n_scenarios, 5, 4, generator=torch.Generator().manual_seed(1), dtype=torch.float64)
    want = score_finals(p, finals)
    for other in (
        _problem(jammer=p.jammer.unsqueeze(1)),
        _problem(Static()),
        _problem(ConstantVelocity((0.0, 0.0)), p.jammer.unsqueeze(1)),
    ):
        got = score_finals(other, finals)
        assert torch.allclose(got.fitness, want.fitness, rtol=1e-12) and torch.equal(got.feasible, want.feasible)
    assert p.paper_jammer and not _problem(ConstantVelocity((0.0, 0.0))).paper_jammer


def test_a_moving_jammer_is_scored_where_it_is_at_each_timeslot():
    p0 = _problem()
    motion = Patrol(((-150.0, 0.0), (0.0, -200.0)), 40.0)
    p = _problem(motion, p0.jammer.unsqueeze(1))
    finals = p.target_cell.sample(p.n_scenarios, 3, 4, generator=torch.Generator().manual_seed(2), dtype=torch.float64)
    got = score_finals(p, finals)
    traj = interpolate(p.starts.unsqueeze(1), finals, 6)  # [S, P, T, N, 2]
    path = motion.path(p.jammers(), 6, DT)  # [S, T, 1, 2]
    per_t = torch.stack([link_metrics(traj[:, :, t], "jammer", path[:, t], p.radio).fitness for t in range(6)], -1)
    assert torch.allclose(got.fitness, per_t.mean(-1), rtol=1e-10)
    assert not torch.allclose(got.fitness, score_finals(p0, finals).fitness, rtol=1e-3)  # the motion matters
    # the computed nulls follow the jammer too
    nul = computed_nulls(p, traj[:, 0])
    assert torch.allclose(nul, nulls_toward(traj[:, 0], path[:, :, 0]), atol=1e-9)


def test_a_reactive_jammer_answers_each_candidate_plan():
    motion = Reactive(30.0)
    jam = torch.tensor([[[60.0, 250.0], [200.0, -150.0]]], dtype=torch.float64).expand(4, 2, 2)
    p = _problem(motion, jam, s=4)
    finals = p.target_cell.sample(4, 3, 4, generator=torch.Generator().manual_seed(5), dtype=torch.float64)
    got = score_finals(p, finals)
    traj = interpolate(p.starts.unsqueeze(1), finals, 6)
    for c in range(3):  # each candidate alone: its own jammer path
        one = traj[:, c : c + 1]
        path = motion.path(p.jammers(), 6, DT, swarm=one)[:, 0]  # [S, T, J, 2]
        f = torch.stack(
            [link_metrics(one[:, 0, t], "strongest", path[:, t], p.radio, multi_jammer=True).fitness for t in range(6)],
            -1,
        ).mean(-1)
        assert torch.allclose(got.fitness[:, c], f, rtol=1e-10)


def test_jammer_paths_are_checked():
    p = _problem(jammer=torch.zeros(6, 2, 2, dtype=torch.float64) + torch.tensor([30.0, 500.0], dtype=torch.float64))
    walk = RandomWalk()
    with pytest.raises(ValueError, match="random_walk.*generator"):
        _problem(walk, p.jammer)
    path = walk.path(p.jammer, 6, DT, generator=torch.Generator().manual_seed(0))
    ok = _problem(walk, p.jammer, path=path)
    assert ok.subset(slice(0, 2)).jammer_path.shape == (2, 6, 2, 2)
    with pytest.raises(ValueError, match=r"jammer_path must have shape \[S, T, J, 2\] = \(6, 6, 2, 2\)"):
        _problem(walk, p.jammer, path=path[:, :5])
    with pytest.raises(ValueError, match="jammer_path\\[:, 0\\] must be the jammers' start positions"):
        _problem(walk, p.jammer, path=path + 1.0)
    with pytest.raises(ValueError, match="reactive jammer's path follows the plan"):
        _problem(Reactive(), p.jammer, path=path)
    with pytest.raises(ValueError, match=r"jammer must have shape \[S, 2\] or \[S, J, 2\]"):
        _problem(jammer=torch.zeros(6, 2, 2, 2, dtype=torch.float64))


# ---------------------------------------------------------------------------------------------
# planners


@pytest.mark.parametrize("motion", [None, Patrol(((120.0, 0.0),), 20.0), Reactive(20.0)])
@pytest.mark.parametrize("algo", ["ga", "cmaes"])
def test_planners_plan_8_uavs_against_two_jammers(algo, motion):
    from uavswarm.planners.cmaes import CMAESConfig
    from uavswarm.planners.ga import GAConfig

    s, n = 3, 8
    geo = GeometryConfig().for_swarm(n)
    g = torch.Generator().manual_seed(4)
    starts = geo.start_cell.sample_separated(s, n, 20.0, generator=g)
    jam = torch.tensor([[40.0, 400.0], [150.0, -300.0]]).expand(s, 2, 2)
    prob = EpochProblem(starts, jam, 2, geometry=geo, jammer_motion=motion)
    cfg = GAConfig(population=20, generations=8) if algo == "ga" else CMAESConfig(budget=400, population=10)
    sol = solve_epoch(algo, prob, generator=torch.Generator().manual_seed(0), cfg=cfg)
    base = solve_epoch("null_to_jammer", prob, generator=None)
    assert sol.finals.shape == (s, n, 2) and bool(sol.score.feasible.all())
    assert bool((sol.score.fitness >= base.score.fitness * (1 - 1e-5)).all())
    assert bool((sol.score.fitness > base.score.fitness).any())
    assert bool(prob.target_cell.contains(sol.finals, atol=1e-4).all())


def test_the_exhaustive_search_refuses_several_or_moving_jammers():
    p = _problem(jammer=torch.zeros(6, 2, 2) + torch.tensor([30.0, 500.0]))
    with pytest.raises(ValueError, match="exhaustive search's tables assume one static jammer; this problem has 2"):
        exhaustive_discrete(p)
    with pytest.raises(ValueError, match="motion 'patrol'"):
        exhaustive_discrete(_problem(Patrol()))


# -- the boundaries and the closed forms, one test per kind of bug ----------------------------------
def test_motion_settings_are_stored_as_given_and_non_finite_ones_refused():
    v = ConstantVelocity(velocity_mps=[3, 4])
    assert v.velocity_mps == (3.0, 4.0) and isinstance(v.velocity_mps, tuple)
    for bad in (math.inf, math.nan):
        with pytest.raises(ValueError, match=f"speed_mps: expected a positive number, got {bad}"):
            Patrol(speed_mps=bad)
        with pytest.raises(ValueError, match=f"max_speed_mps: expected a positive number, got {bad}"):
            RandomWalk(max_speed_mps=bad)


def test_motions_in_3d_keep_the_altitude():
    initial = torch.tensor([[[10.0, 20.0, 35.0]]], dtype=torch.float64)  # [S, J, 3]
    p = ConstantVelocity(velocity_mps=(2.0, -1.0)).path(initial, 4, 2.0)
    t = torch.arange(4, dtype=torch.float64) * 2.0
    want = torch.stack([10.0 + 2.0 * t, 20.0 - t, torch.full_like(t, 35.0)], -1)
    assert p.shape == (1, 4, 1, 3) and torch.allclose(p[0, :, 0], want, atol=1e-12)
    q = Patrol(waypoints=((30.0, 0.0),), speed_mps=5.0).path(initial, 3, 2.0)
    want = torch.tensor([[10.0, 20.0, 35.0], [20.0, 20.0, 35.0], [30.0, 20.0, 35.0]], dtype=torch.float64)
    assert torch.allclose(q[0, :, 0], want, atol=1e-12)


def test_a_patrol_path_is_computed_in_the_positions_dtype():
    """Past a corner at 100.3 m (not a float32 number) the float64 path is exact: out at 10 m/s to
    100.3 m, back toward the start: at t = 12 s the jammer is at 100.3 - 19.7 = 80.6 m."""
    initial = torch.zeros(1, 1, 2, dtype=torch.float64)
    p = Patrol(waypoints=((100.3, 0.0),), speed_mps=10.0).path(initial, 2, 12.0)
    assert p.dtype == torch.float64
    assert p[0, 1, 0, 0].item() == pytest.approx(80.6, abs=1e-10)


def test_a_reactive_jammer_checks_every_dimension_of_the_swarm():
    initial = torch.zeros(2, 1, 2)
    good = torch.zeros(2, 1, 3, 4, 2)  # [S, P, T, N, 2]
    Reactive().path(initial, 3, 1.0, swarm=good)
    for shape in ((3, 1, 3, 4, 2), (2, 1, 4, 4, 2), (2, 1, 3, 4, 3), (2, 3, 4, 2)):
        with pytest.raises(ValueError, match=r"swarm must have shape \[S=2, P, T=3, N, 2\]"):
            Reactive().path(initial, 3, 1.0, swarm=torch.zeros(shape))
