"""3-D flight: positions [..., N, 3] in the kernel, the collision rules and the planners, exactly
the 2-D results at one altitude, a hand-computed vertical link budget, a per-sample 3-D
reference, invariances, and the 16-UAV 3-D world."""

import dataclasses
import math

import pytest
import torch

from uavswarm.physics.geometry import (
    GeometryConfig,
    check_collisions,
    interpolate,
    keep_formation,
    sample_separated_box,
)
from uavswarm.physics.radio import RadioConfig, link_metrics
from uavswarm.planners.cmaes import CMAESConfig
from uavswarm.problems.epoch import EpochProblem, score_finals
from uavswarm.problems.worlds import WorldConfig

GEO3 = GeometryConfig(altitude_m=(30.0, 120.0))


def _lift(p, z):
    return torch.cat([p, torch.full_like(p[..., :1], z)], -1)


def _scene(g, b, n, j, dtype=torch.float64):
    pos = torch.rand(b, n, 2, generator=g, dtype=dtype) * 80.0
    jam = torch.rand(b, j, 2, generator=g, dtype=dtype) * 1000.0 - 500.0
    return pos, jam


@pytest.mark.parametrize("preset", ["standard", "released"])
@pytest.mark.parametrize("n, j", [(4, 1), (6, 3), (17, 2)])
def test_at_one_altitude_the_3d_kernel_is_the_2d_one_exactly(preset, n, j, monkeypatch):
    """Bitwise on the same (tensorized) path; to round-off against the unrolled path the plane
    takes below 16 UAVs (the two plane paths agree to 1e-12 themselves)."""
    from uavswarm.physics import radio

    cfg = RadioConfig.preset(preset)
    g = torch.Generator().manual_seed(n + j)
    pos, jam = _scene(g, 40, n, j)
    nul = torch.rand(40, n, generator=g, dtype=torch.float64) * 360.0
    for dtype in (torch.float64, torch.float32):
        p, q = pos.to(dtype), jam.to(dtype)
        unrolled = link_metrics(p, "strongest", q, cfg, multi_jammer=True)
        with monkeypatch.context() as mp:
            mp.setattr(radio.kernels, "DENSE_FROM_N", 2)  # the plane through the tensorized path too
            flat = link_metrics(p, "strongest", q, cfg, multi_jammer=True)
            flat_nul = link_metrics(p, nul.to(dtype), q, cfg, multi_jammer=True)
        for z in (0.0, 75.0):
            high = link_metrics(_lift(p, z), "strongest", _lift(q, z), cfg, multi_jammer=True)
            assert torch.equal(high.fitness, flat.fitness) and torch.equal(high.capacity, flat.capacity)
            assert torch.equal(high.used, flat.used)
            tol = 1e-12 if dtype == torch.float64 else 2e-5
            assert torch.allclose(high.fitness, unrolled.fitness, rtol=tol)
        b = link_metrics(_lift(p, 50.0), nul.to(dtype), _lift(q, 50.0), cfg, multi_jammer=True)
        assert torch.equal(flat_nul.fitness, b.fitness)


def _ref3(pos, jams, cfg):
    """An independent 3-D link budget in plain math (vectors, acos of dot products), nulls in 3-D
    at each UAV's strongest jammer, routed links through the 2-D reference's routing."""
    from benchmarks import reference

    n = len(pos)

    def sub(a, b):
        return [a[i] - b[i] for i in range(3)]

    def ang(u, v):
        c = sum(a * b for a, b in zip(u, v)) / math.sqrt(sum(a * a for a in u) * sum(b * b for b in v))
        return math.degrees(math.acos(max(-1.0, min(1.0, c))))

    cen = [sum(p[i] for p in pos) / n for i in range(3)]
    p0 = [
        [
            reference.received_dbm(
                cfg.jammer_power_dbm,
                reference.jammer_gain_db(ang(sub(pj, jm), sub(cen, jm))),
                0.0,
                math.dist(jm, pj),
                cfg,
            )
            for jm in jams
        ]
        for pj in pos
    ]
    axis = [sub(jams[max(range(len(jams)), key=lambda k: p0[i][k])], pos[i]) for i in range(n)]
    interf = [
        10
        * math.log10(
            sum(
                10 ** ((p0[i][k] + reference.null_gain_db(ang(sub(jams[k], pos[i]), axis[i]))) / 10)
                for k in range(len(jams))
            )
        )
        for i in range(n)
    ]
    noise = 10 ** (cfg.noise_dbm / 10)
    cap = [[0.0] * n for _ in range(n)]
    for i in range(n):
        for j in range(n):
            if i != j:
                gt = reference.null_gain_db(ang(sub(pos[j], pos[i]), axis[i]))
                gr = reference.null_gain_db(ang(sub(pos[i], pos[j]), axis[j]))
                s = reference.received_dbm(cfg.uav_power_dbm, gt, gr, math.dist(pos[i], pos[j]), cfg)
                sinr = 10 ** (s / 10) / (10 ** (interf[j] / 10) + noise)
                cap[i][j] = cfg.bandwidth_hz * math.log1p(sinr) / math.log(2.0)
    return reference._count(cap, n, "routed", cfg)


@pytest.mark.parametrize("n, j", [(3, 1), (5, 2), (8, 3)])
def test_the_3d_kernel_matches_a_per_sample_3d_reference(n, j):
    cfg = RadioConfig.preset("standard")
    g = torch.Generator().manual_seed(3 * n + j)
    pos = torch.rand(10, n, 3, generator=g, dtype=torch.float64) * torch.tensor(
        [80.0, 80.0, 100.0], dtype=torch.float64
    )
    jam = torch.rand(10, j, 3, generator=g, dtype=torch.float64) * torch.tensor(
        [1000.0, 1000.0, 50.0], dtype=torch.float64
    ) - torch.tensor([500.0, 500.0, 0.0], dtype=torch.float64)
    m = link_metrics(pos, "strongest", jam, cfg, multi_jammer=True)
    for b in range(10):
        cap, used, c_avg, c_min, fit = _ref3(pos[b].tolist(), jam[b].tolist(), cfg)
        assert m.c_avg[b].item() == pytest.approx(c_avg, rel=1e-7)
        assert m.c_min[b].item() == pytest.approx(c_min, rel=1e-7)
        assert m.used[b].tolist() == used


def test_a_vertical_link_budget_by_hand():
    """Two UAVs stacked 30 m apart, the jammer 1 km away at their mid altitude: each null points
    at the jammer in azimuth and elevation."""
    cfg = RadioConfig.preset("standard")
    pos = torch.tensor([[0.0, 0.0, 50.0], [0.0, 0.0, 80.0]], dtype=torch.float64)
    jam = torch.tensor([[1000.0, 0.0, 65.0]], dtype=torch.float64)
    m = link_metrics(pos, "strongest", jam, cfg, multi_jammer=True)
    # each null axis points at the jammer, 15 m above UAV 0 and 15 m below UAV 1 at 1 km: the partner
    # (straight up, straight down) is 90 - atan(15 / 1000) degrees off both axes
    off = 90.0 - math.degrees(math.atan2(15.0, 1000.0))
    g = -15.0 + 25.0 * math.tanh((off - 40.0) / 50.0)
    s = 20.0 + 2 * g - (30.0 + 27.0 * math.log10(30.0))
    d = math.dist((0.0, 0.0, 50.0), (1000.0, 0.0, 65.0))
    lobe = math.degrees(math.atan2(15.0, 1000.0) - math.atan2(0.0, 1000.0))  # centroid at 65 m, UAV 0 at 50 m
    tab = [(0.0, 10.0), (45.0, 5.94)]
    gj = tab[0][1] + (tab[1][1] - tab[0][1]) * abs(lobe) / 45.0
    i_dbm = 100.0 + gj + (-30.0) - (30.0 + 27.0 * math.log10(d))  # the null points exactly at the jammer
    assert m.interference_dbm[0].item() == pytest.approx(i_dbm, abs=1e-9)
    sinr = 10 ** (s / 10) / (10 ** (i_dbm / 10) + 10 ** (-100 / 10))
    assert m.capacity[1, 0].item() == pytest.approx(cfg.bandwidth_hz * math.log2(1 + sinr), rel=1e-9)


def test_3d_scenes_are_invariant_to_a_turn_about_the_vertical_and_to_permuting_uavs():
    g = torch.Generator().manual_seed(5)
    pos = torch.rand(30, 6, 3, generator=g, dtype=torch.float64) * 90.0
    jam = torch.rand(30, 2, 3, generator=g, dtype=torch.float64) * 800.0 - 400.0
    base = link_metrics(pos, "strongest", jam, multi_jammer=True)
    a = 1.1
    rot = torch.tensor(
        [[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]], dtype=torch.float64
    )
    turned = link_metrics(pos @ rot.T, "strongest", jam @ rot.T, multi_jammer=True)
    assert torch.allclose(base.fitness, turned.fitness, rtol=1e-9)
    perm = torch.tensor([3, 0, 5, 1, 4, 2])
    permuted = link_metrics(pos[:, perm], "strongest", jam, multi_jammer=True)
    assert torch.allclose(base.fitness, permuted.fitness, rtol=1e-10)
    assert torch.allclose(permuted.capacity, base.capacity[:, perm][:, :, perm], rtol=1e-10)


def test_the_collision_rules_in_3d():
    # stacked 25 m apart vertically: fine; 15 m apart: a violation; at one altitude the 2-D result
    two = torch.tensor([[[0.0, 0.0, 50.0], [0.0, 0.0, 75.0]]]).expand(6, 2, 3)
    assert not bool(check_collisions(two, 2, 20.0).violated)
    close = two.clone()
    close[:, 1, 2] = 65.0
    assert bool(check_collisions(close, 3, 20.0).violated)
    # crossing in the horizontal plane but 30 m apart in altitude: rule 3 holds in 3-D
    s = torch.tensor([[0.0, 0.0, 40.0], [100.0, 0.0, 70.0]], dtype=torch.float64)
    f = torch.tensor([[100.0, 0.0, 40.0], [0.0, 0.0, 70.0]], dtype=torch.float64)
    traj = interpolate(s, f, 6)
    assert not bool(check_collisions(traj, 3, 20.0).violated)
    assert bool(check_collisions(traj[..., :2], 3, 20.0).violated)
    g = torch.Generator().manual_seed(0)
    p = torch.rand(20, 6, 5, 2, generator=g, dtype=torch.float64) * 60
    for rule in (2, 3):
        r2, r3 = check_collisions(p, rule, 20.0), check_collisions(_lift(p, 33.0), rule, 20.0)
        assert torch.equal(r2.violated, r3.violated) and torch.allclose(r2.pair_rows, r3.pair_rows, rtol=1e-12)


def test_the_problem_and_its_plans_in_3d():
    g = torch.Generator().manual_seed(2)
    starts = sample_separated_box(5, 6, (0.0, 0.0, 30.0), (85.0, 85.0, 120.0), 20.0, generator=g, dtype=torch.float64)
    assert starts.shape == (5, 6, 3) and float(starts[..., 2].min()) >= 30.0
    d = torch.cdist(starts, starts) + torch.eye(6) * 1e9
    assert float(d.min()) >= 20.0
    geo = GEO3.for_swarm(6)
    jam = torch.tensor([[50.0, 500.0, 10.0], [50.0, -400.0, 200.0]], dtype=torch.float64).expand(5, 2, 3)
    prob = EpochProblem(starts, jam, 3, geometry=geo)
    kept = keep_formation(starts, prob.target_cell, geo.corridor_shift_m, geo.altitude_m)
    assert torch.equal(kept[..., 2], starts[..., 2])
    flat = EpochProblem(starts[..., :2], jam[..., :2], 3, geometry=GeometryConfig().for_swarm(6))
    at_one = EpochProblem(_lift(starts[..., :2], 60.0), _lift(jam[..., :2], 60.0), 3, geometry=geo)
    fin = flat.target_cell.sample(5, 4, 6, generator=g, dtype=torch.float64)
    # the plane's 6 UAVs take the unrolled kernel, 3-D the tensorized one: equal to round-off
    assert torch.allclose(score_finals(flat, fin).fitness, score_finals(at_one, _lift(fin, 60.0)).fitness, rtol=1e-12)
    from uavswarm.planners.cmaes import CMAESConfig
    from uavswarm.planners.ga import GAConfig
    from uavswarm.planners.scenarios import null_to_jammer, solve_epoch

    base = null_to_jammer(prob).score
    for algo, cfg in (
        ("ga", GAConfig(population=16, generations=6)),
        ("cmaes", CMAESConfig(budget=300, population=12)),
    ):
        sol = solve_epoch(algo, prob, generator=torch.Generator().manual_seed(0), cfg=cfg)
        assert sol.finals.shape == (5, 6, 3) and bool(sol.score.feasible.all())
        assert bool((sol.finals[..., 2] >= 30.0 - 1e-4).all() and (sol.finals[..., 2] <= 120.0 + 1e-4).all())
        assert bool((sol.score.fitness >= base.fitness * (1 - 1e-5)).all())
    with pytest.raises(ValueError, match=r"starts must have shape \[S, N, 3\]"):
        EpochProblem(starts[..., :2], jam, 3, geometry=geo)
    with pytest.raises(ValueError, match="jammer must have shape"):
        EpochProblem(starts, jam[..., :2], 3, geometry=geo)


def test_the_16_uav_3d_world_with_three_jammers():
    from tests.test_entry_points import composed
    from uavswarm.workflows.config import build_run_config

    run = build_run_config(composed("scenario=swarm16_3d", "scenario.scenes=4"))
    w = run.scenario_params
    assert (w.n_uavs, w.n_jammers, w.altitude_m) == (16, 3, (30.0, 120.0))
    prob = w.problems(2, run.radio, run.geometry)
    assert prob.starts.shape == (4, 16, 3) and prob.jammer.shape == (4, 3, 3)
    assert prob.geometry.altitude_m == (30.0, 120.0)
    d = torch.cdist(prob.starts.double(), prob.starts.double()) + torch.eye(16) * 1e9
    assert float(d.min()) >= 20.0 - 1e-4
    with pytest.raises(ValueError, match="altitude_m"):
        WorldConfig(altitude_m=(50.0, 10.0))
    with pytest.raises(ValueError, match=r"jammers\[0\]: expected \[x_min, x_max, y_min, y_max\] or"):
        WorldConfig(jammers=((0.0, 1.0, 2.0, 3.0, 4.0),))


def test_the_16_uav_3d_world_with_arrays_plans_through_the_3d_repair():
    """swarm16_3d_array: the 3-D world with a 4-element ULA on every UAV (three nulls for three
    jammers): far above the single-null pattern's formation plan, and CMA-ES under rule 3 (every
    candidate through the 3-D repair) returns feasible plans inside the cell and the band."""
    from tests.test_entry_points import composed
    from uavswarm.physics.antenna import ArrayAntenna
    from uavswarm.planners.scenarios import null_to_jammer, progressing
    from uavswarm.workflows import artifacts
    from uavswarm.workflows.config import build_run_config

    run = build_run_config(composed("scenario=swarm16_3d_array", "scenario.scenes=2"))
    assert run.radio.uav_antenna == ArrayAntenna() and run.scenario_params.altitude_m == (30.0, 120.0)
    prob = run.scenario_params.problems(3, run.radio, run.geometry)
    single = build_run_config(composed("scenario=swarm16_3d", "scenario.scenes=2"))
    base = null_to_jammer(single.scenario_params.problems(3, single.radio, single.geometry))
    arr = null_to_jammer(prob)
    assert bool((arr.score.fitness > 1e3 * base.score.fitness).all())
    cfg = dataclasses.replace(artifacts.planner_of(run, "cmaes", 3), stages=(CMAESConfig(budget=60, population=10),))
    sol = progressing(prob, cfg, generator=torch.Generator().manual_seed(0))
    assert bool(sol.score.feasible.all()) and bool((sol.score.fitness >= arr.score.fitness * (1 - 1e-5)).all())
    assert not bool(check_collisions(sol.trajectory.double(), 3, continuous=True).violated.any())
    z = sol.finals[..., 2]
    assert bool(((z >= 30.0) & (z <= 120.0)).all()) and bool(prob.target_cell.contains(sol.finals[..., :2]).all())
