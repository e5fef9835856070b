import math

import pytest
import torch

from uavswarm.physics.geometry import (
    AdaptiveFrame,
    Cell,
    GeometryConfig,
    check_collisions,
    closest_approach,
    interpolate,
    limit_steps,
    pairwise_distances,
    rotate,
    speed_excess,
    speed_violations,
    step_lengths,
    within_reach,
)


def test_cells_and_grids():
    g = GeometryConfig()
    start = g.start_cell.grid(4)
    assert start.shape == (16, 2)
    assert sorted(set(start[:, 0].tolist())) == [0, 20, 40, 60] and sorted(set(start[:, 1].tolist())) == [0, 20, 40, 60]
    target = g.target_cell.grid(4)
    assert sorted(set(target[:, 0].tolist())) == [60, 80, 100, 120]
    assert g.start_cell.shifted(g.corridor_shift_m) == g.target_cell
    pts = g.target_cell.sample(1000, generator=torch.Generator().manual_seed(0))
    assert bool(g.target_cell.contains(pts).all())
    assert g.max_step_m == pytest.approx(44.6)
    with pytest.raises(ValueError, match="x_min <= x_max"):
        Cell(10, 0, 0, 1)


def test_a_cell_s_grid_and_shift():
    """The grid includes the edges, x fastest, in the dtype asked for; n = 2 is the corners and
    n < 2 is refused by name. A shift moves both bounds of each axis."""
    c = Cell(0.0, 60.0, 10.0, 40.0)
    assert c.grid(2).tolist() == [[0.0, 10.0], [60.0, 10.0], [0.0, 40.0], [60.0, 40.0]]
    g = c.grid(3, dtype=torch.float64)
    assert g.dtype == torch.float64 and g.shape == (9, 2)
    assert g[:3].tolist() == [[0.0, 10.0], [30.0, 10.0], [60.0, 10.0]] and g[3].tolist() == [0.0, 25.0]
    for bad in (1, 2.0, "4"):
        with pytest.raises(ValueError, match=f"^grid resolution n must be an int >= 2, got {bad!r}$"):
            c.grid(bad)
    assert c.shifted(5.0, -3.0) == Cell(5.0, 65.0, 7.0, 37.0)
    assert c.shifted(dy=2.0) == Cell(0.0, 60.0, 12.0, 42.0)


def test_interpolation_is_the_linear_blend():
    start = torch.tensor([[0.0, 0.0], [10.0, 60.0]])
    final = torch.tensor([[100.0, 50.0], [110.0, 0.0]])
    traj = interpolate(start, final, 6)
    assert traj.shape == (6, 2, 2)
    assert torch.equal(traj[0], start) and torch.allclose(traj[-1], final)
    assert torch.allclose(traj[2], start + 0.4 * (final - start))
    steps = step_lengths(traj)
    assert torch.allclose(steps, torch.linalg.vector_norm(final - start, dim=-1).expand(5, 2) / 5)


def test_speed_limit():
    g = GeometryConfig()
    start = torch.tensor([[[0.0, 0.0]], [[0.0, 0.0]]])
    final = torch.tensor([[[120.0, 60.0]], [[300.0, 0.0]]])  # 26.8 m per step (the worst case of the cells) and 60 m
    assert speed_violations(interpolate(start, final), g.max_step_m).tolist() == [False, True]
    fixed = within_reach(start, final, g.max_displacement_m)
    assert torch.equal(fixed[0], final[0])  # the released geometry never binds: bit for bit
    assert fixed[1, 0].tolist() == pytest.approx([5 * 44.6, 0.0])
    assert not bool(speed_violations(interpolate(start, fixed), g.max_step_m).any())
    # with the cell: into the disc of 223 m about the start and (within rounding) the cell
    lo, hi = (0.0, 0.0), (300.0, 10.0)
    boxed = within_reach(start, torch.tensor([[[250.0, 200.0]], [[300.0, 300.0]]]), g.max_displacement_m, lo, hi)
    assert torch.linalg.vector_norm(boxed, dim=-1).max().item() <= g.max_displacement_m * (1 + 1e-6)
    assert boxed[..., 1].max().item() <= 10.0 + 1e-3 and boxed[..., 0].min().item() > 200.0


def test_rotation_round_trip_and_target_on_x_axis():
    g = torch.Generator().manual_seed(1)
    starts = torch.rand(50, 4, 2, generator=g, dtype=torch.float64) * 60
    target = torch.rand(50, 2, generator=g, dtype=torch.float64) * 2000 - 1000
    frame = AdaptiveFrame.from_target(starts, target)
    t_in = frame.to_frame(target)
    com = starts.mean(-2)
    assert torch.allclose(t_in[:, 1], com[:, 1], atol=1e-9)  # target straight along +x of the centre
    assert torch.all(t_in[:, 0] > com[:, 0])
    s_in = frame.to_frame(starts)
    assert torch.allclose(pairwise_distances(s_in), pairwise_distances(starts), atol=1e-9)
    assert torch.allclose(frame.from_frame(s_in), starts, atol=1e-12)
    traj = torch.rand(50, 6, 4, 2, generator=g, dtype=torch.float64)
    assert torch.allclose(frame.from_frame(frame.to_frame(traj)), traj, atol=1e-12)
    assert rotate(torch.tensor([1.0, 0.0]), 90.0, torch.zeros(2)).tolist() == pytest.approx([0.0, 1.0], abs=1e-7)


def test_closest_approach_closed_forms():
    # two UAVs crossing at right angles, 5 m off the crossing point: r(s) = (35 - 60 s, 60 s - 30),
    # closest at s = 65/120 with distance 2.5 * sqrt(2)
    p0 = torch.tensor([[-30.0, 0.0], [5.0, -30.0]], dtype=torch.float64)
    p1 = torch.tensor([[30.0, 0.0], [5.0, 30.0]], dtype=torch.float64)
    assert closest_approach(p0, p1)[0, 1].item() == pytest.approx(2.5 * math.sqrt(2), abs=1e-12)
    # parallel motion: distance constant; diverging: closest at s = 0
    assert closest_approach(p0, p0 + 10)[0, 1].item() == pytest.approx(math.hypot(35, 30))
    q1 = torch.tensor([[-60.0, 0.0], [5.0, -60.0]], dtype=torch.float64)
    assert closest_approach(p0, q1)[0, 1].item() == pytest.approx(math.hypot(35, 30))


def test_rule3_continuous_catches_a_crossing_between_timeslots():
    # A: (0, 0) -> (40, 40), B: (40, 0) -> (0, 40) in one timeslot: 40 m apart at both timeslots, 0 m halfway
    traj = torch.tensor([[[0.0, 0.0], [40.0, 0.0]], [[40.0, 40.0], [0.0, 40.0]]])
    cont = check_collisions(traj, 3)
    sampled = check_collisions(traj, 3, continuous=False)
    assert cont.violated.item() and not sampled.violated.item()
    assert cont.min_distance.item() == pytest.approx(0.0, abs=1e-6)
    assert sampled.min_distance.item() == pytest.approx(40.0)
    assert cont.pair_list() == [(0, 1)]
    assert not check_collisions(traj, 2).violated.item()  # the finals are 40 m apart
    assert not check_collisions(traj, 1).violated.item()


def test_rule2_finals_and_exact_boundary():
    finals = torch.tensor([[60.0, 0.0], [80.0, 0.0], [120.0, 60.0], [100.0, 60.0]])  # pairs exactly 20 m apart: allowed
    start = torch.tensor([[0.0, 0.0], [0.0, 5.0], [60.0, 60.0], [60.0, 50.0]])  # starts collide: rule 2 ignores them
    traj = interpolate(start, finals)
    rep = check_collisions(traj, 2)
    assert not rep.violated.item() and rep.min_distance.item() == pytest.approx(20.0)
    close = finals.clone()
    close[1] = torch.tensor([79.0, 0.0])
    rep = check_collisions(interpolate(start, close), 2)
    assert rep.violated.item() and rep.pair_list() == [(0, 1)]
    assert rep.pairs[0, 1] and rep.pairs[1, 0] and not rep.pairs[2, 3]
    assert check_collisions(traj, 3).violated.item()  # the starts are 5 m apart


def test_random_finals_collide_85_7_percent_of_the_time():
    cell = GeometryConfig().target_cell
    finals = cell.sample(200_000, 4, generator=torch.Generator().manual_seed(3), dtype=torch.float64)
    rep = check_collisions(finals.unsqueeze(-3), 2)
    assert rep.violated.shape == (200_000,)
    assert rep.rate() == pytest.approx(0.857, abs=0.004)  # MODEL.md section 3 (the paper reports 85.58 %)


def test_batched_reports_per_epoch():
    traj = torch.zeros(3, 2, 6, 4, 2)  # [batch, epoch, T, N, 2], everything stacked: all collide
    traj[..., 0] = torch.arange(4.0) * 25  # ... except spread along x by 25 m
    rep = check_collisions(traj, 3)
    assert rep.violated.shape == (3, 2) and not bool(rep.violated.any())
    traj[1, 1, 3, 2, 0] = 26.0  # one UAV jumps next to another at one timeslot
    rep = check_collisions(traj, 3)
    assert rep.violated.tolist() == [[False, False], [False, True], [False, False]]
    assert rep.pair_list((1, 1)) == [(1, 2)]


def test_linear_blend_closest_approach_is_that_of_the_whole_segment():
    # a linear blend moves every UAV at constant velocity, so checking the single segment
    # start -> final equals checking the five timeslot-to-timeslot segments
    g = torch.Generator().manual_seed(5)
    start = torch.rand(3000, 4, 2, generator=g, dtype=torch.float64) * 60
    final = torch.rand(3000, 4, 2, generator=g, dtype=torch.float64) * 60 + torch.tensor(
        [60.0, 0.0], dtype=torch.float64
    )
    traj = interpolate(start, final)
    full = check_collisions(traj, 3)
    seg = check_collisions(traj[..., [0, -1], :, :], 3)
    assert torch.equal(full.violated, seg.violated)
    assert torch.allclose(full.pair_rows, seg.pair_rows, atol=1e-9)


def _ks(a, b):
    """Two-sample Kolmogorov-Smirnov statistic."""
    import numpy as np

    a, b = np.sort(a), np.sort(b)
    grid = np.concatenate([a, b])
    return float(
        np.abs(np.searchsorted(a, grid, side="right") / a.size - np.searchsorted(b, grid, side="right") / b.size).max()
    )


def test_sample_separated_is_uniform_over_the_feasible_set():
    """Staged rejection must give the joint-rejection distribution: every pair >= 20 m, inside
    the cell, exchangeable UAVs, and the same law as drawing whole formations and keeping the
    feasible ones (checked by KS statistics against an independent joint sampler)."""
    import numpy as np

    cell = Cell(0.0, 60.0, 0.0, 60.0)
    k = 60_000
    f = cell.sample_separated(k, 4, 20.0, generator=torch.Generator().manual_seed(3), dtype=torch.float64)
    assert f.shape == (k, 4, 2)
    assert bool(((f >= 0) & (f <= 60)).all())
    d = torch.cdist(f, f) + torch.eye(4, dtype=f.dtype) * 1e9
    assert float(d.min()) >= 20.0
    same = cell.sample_separated(k, 4, 20.0, generator=torch.Generator().manual_seed(3), dtype=torch.float64)
    assert torch.equal(same, f)

    rng = np.random.default_rng(11)
    cand = rng.uniform(0, 60, size=(600_000, 4, 2))
    dd = np.linalg.norm(cand[:, :, None] - cand[:, None], axis=-1) + np.eye(4) * 1e9
    joint = cand[dd.min(axis=(1, 2)) >= 20.0][:k]
    assert joint.shape[0] == k  # joint acceptance is ~14 %
    crit = 1.95 * math.sqrt(2.0 / k)  # KS critical value at alpha = 0.001
    ours = f.numpy()
    for name, stat in {
        "min pair distance": lambda z: (np.linalg.norm(z[:, :, None] - z[:, None], axis=-1) + np.eye(4) * 1e9).min(
            axis=(1, 2)
        ),
        "x of UAV 0": lambda z: z[:, 0, 0],
        "y of UAV 3": lambda z: z[:, 3, 1],
        "distance of UAV 1 to UAV 2": lambda z: np.linalg.norm(z[:, 1] - z[:, 2], axis=-1),
    }.items():
        assert _ks(stat(ours), stat(joint)) < crit, name
    # the UAVs are exchangeable: UAV 0 and UAV 3 have the same law (a sequential sampler that
    # redraws only the last point until it fits would fail this)
    r = np.linalg.norm(ours - 30.0, axis=-1)
    assert _ks(r[:, 0], r[:, 3]) < crit


def test_rule3_continuous_check_against_a_brute_force_oracle():
    """Random multi-segment trajectories (six random waypoints per UAV, not linear blends): the
    continuous closest approach of every pair equals a brute-force minimum over 4,001 points per
    segment, to the sampling error, and the violations agree away from the threshold."""
    g = torch.Generator().manual_seed(11)
    traj = torch.rand(300, 6, 4, 2, generator=g, dtype=torch.float64) * torch.tensor([120.0, 60.0], dtype=torch.float64)
    sep = 3.0  # a smaller separation than 20 m, so that both outcomes occur on random waypoints
    rep = check_collisions(traj, 3, sep, continuous=True)
    s = torch.linspace(0, 1, 4001, dtype=torch.float64).view(1, 1, -1, 1, 1)
    a, b = traj[:, :-1].unsqueeze(2), traj[:, 1:].unsqueeze(2)
    dense = (a + s * (b - a)).flatten(1, 2)  # [B, 5 * 4001, N, 2]
    brute = []
    for i in range(4):
        for j in range(i + 1, 4):
            brute.append(torch.linalg.vector_norm(dense[:, :, i] - dense[:, :, j], dim=-1).amin(1))
    brute = torch.stack(brute, -1)  # [B, P] in triu order
    # the sampled minimum is never below the exact one, and above it by at most the step's reach
    step = 2 * torch.linalg.vector_norm(traj[:, 1:] - traj[:, :-1], dim=-1).amax(-1).amax(-1) / 4000
    assert bool((brute >= rep.pair_rows - 1e-9).all())
    assert bool((brute - rep.pair_rows <= step.unsqueeze(-1) + 1e-9).all())
    oracle = (brute < sep).any(-1)
    clear = ((brute - sep).abs() > step.unsqueeze(-1)).all(-1)
    assert bool(clear.sum() > 250)
    assert torch.equal(rep.violated[clear], oracle[clear])
    assert 0.2 < float(oracle.double().mean()) < 1.0  # both outcomes occur


def test_rule3_repair_pushes_crossing_paths_apart_at_their_closest_approach():
    """Two UAVs that swap sides head-on (their relative position passes through 0 halfway) and a
    pair that cuts a corner: the rule-3 repair moves the finals apart at each pair's closest
    approach (a final moved by d moves the pair at tau* by tau* d), so the plan becomes feasible
    under the continuous check with the finals a few metres from the planned ones; the blend
    toward the formation-keeping plan (the fallback) would move them by tens of metres."""
    from uavswarm.physics.geometry import repair_finals

    cell = GeometryConfig().target_cell
    starts = torch.tensor([[[10.0, 30.0], [50.0, 30.0]]], dtype=torch.float64)
    finals = torch.tensor([[[110.0, 30.0], [70.0, 30.0]]], dtype=torch.float64)
    assert bool(check_collisions(interpolate(starts, finals), 3).violated.all())  # they meet halfway
    fixed = repair_finals(starts, finals, 3, cell, timeslots=6)
    assert not bool(check_collisions(interpolate(starts, fixed), 3).violated.any())
    moved = torch.linalg.vector_norm(fixed - finals, dim=-1)
    # r(1/2) = 0: the first round moves each final 20 m / 2 / (1/2) = 20 m across the motion, the
    # next ones less (tau* moves to 0.4); symmetric, and well short of the 40 m of the fallback
    # (the formation-keeping plan puts each UAV where the other was planned)
    assert 20.0 <= float(moved.min()) and float(moved.max()) < 25.0
    assert float(moved[0, 0]) == pytest.approx(float(moved[0, 1]), rel=1e-9)
    assert float(closest_approach(starts, fixed)[0, 0, 1]) == pytest.approx(20.0, abs=0.05)
    # a pair whose finals are 30 m apart but whose paths pass 12 m apart: pushed at tau* only
    starts = torch.tensor([[[0.0, 0.0], [0.0, 40.0]]], dtype=torch.float64)
    finals = torch.tensor([[[90.0, 50.0], [100.0, 21.7]]], dtype=torch.float64)
    before = float(closest_approach(starts, finals)[0, 0, 1])
    fixed = repair_finals(starts, finals, 3, cell, timeslots=6)
    assert before < 20.0 and not bool(check_collisions(interpolate(starts, fixed), 3).violated.any())
    assert float(torch.linalg.vector_norm(fixed - finals, dim=-1).max()) < 20.0


@pytest.mark.parametrize("rule, n", [(2, 8), (3, 4), (3, 8), (2, 16)])
def test_the_repair_of_a_swarm_is_the_same_alone_and_in_any_batch(rule, n):
    """The repair works on the swarms still short only, and falls back for the plans that still
    break the rule only: each swarm's repaired plan, bit for bit, is the one it gets alone, in a
    batch mixing plans that are feasible at once, ones the push-apart settles in a few rounds,
    ones it never settles and ones outside the cell, and with candidates [S, P, N, 2]."""
    from uavswarm.physics.geometry import repair_finals

    geo = GeometryConfig()
    cell = geo.target_cell
    g = torch.Generator().manual_seed(11 + n)
    c, k, gap = geo.start_cell, (3, 4)[n > 9], (25.0, 18.0)[n > 9]  # a jittered grid: up to 9 UAVs separated
    grid = torch.stack(torch.meshgrid(torch.arange(k + 0.0), torch.arange(k + 0.0), indexing="ij"), -1).view(-1, 2)
    starts = torch.tensor([c.x_min + 4.0, c.y_min + 4.0]) + gap * grid[:n] + torch.rand(24, n, 2, generator=g)
    kept = starts + torch.tensor([geo.corridor_shift_m, 0.0])
    noise = torch.randn(24, n, 2, generator=g) * torch.tensor([0.0, 2.0, 8.0, 40.0]).repeat(6).view(24, 1, 1)
    finals = kept + noise
    finals[5] = finals[5] + 300.0  # outside the cell
    finals[7] = kept[7, :1].expand(n, 2)  # every UAV on one point
    whole = repair_finals(starts, finals, rule, cell)
    for s in range(24):
        alone = repair_finals(starts[s : s + 1], finals[s : s + 1], rule, cell)
        assert torch.equal(alone[0], whole[s]), s
    cands = repair_finals(starts.view(4, 6, n, 2), finals.view(4, 6, n, 2), rule, cell)
    assert torch.equal(cands.view(24, n, 2), whole)
    moved = (whole != finals).flatten(1).any(-1)
    assert bool(moved.any()) and (n > 9 or not bool(moved.all()))  # some plans kept, some repaired


@pytest.mark.parametrize("rule", [2, 3])
def test_the_repair_in_3d_equals_the_planes_at_one_altitude_and_separates_in_the_band(rule):
    """In 3-D the repair pushes along the 3-D pair axis and clips to the cell and the altitude
    band: with every UAV at one altitude it returns the plane's repair (z unchanged); UAVs stacked
    on one vertical are split vertically while the band allows, and random 3-D plans come out
    feasible under the rule's 3-D check, inside the cell and the band."""
    from uavswarm.physics.geometry import repair_finals

    cell = GeometryConfig().target_cell
    g = torch.Generator().manual_seed(7)
    starts = GeometryConfig().start_cell.sample(32, 4, generator=g, dtype=torch.float64)
    finals = cell.sample(32, 4, generator=g, dtype=torch.float64)
    flat = repair_finals(starts, finals, rule, cell)
    z = torch.full((32, 4, 1), 50.0, dtype=torch.float64)
    up = repair_finals(torch.cat([starts, z], -1), torch.cat([finals, z], -1), rule, cell, altitude_m=(30.0, 90.0))
    assert torch.allclose(up[..., :2], flat, atol=1e-9) and bool((up[..., 2] == 50.0).all())
    # two UAVs planned 5 m above one another (rule 2: at the finals): pushed apart along z to 20 m
    s2 = torch.tensor([[[0.0, 0.0, 40.0], [0.0, 30.0, 40.0]]], dtype=torch.float64)
    f2 = torch.tensor([[[90.0, 30.0, 50.0], [90.0, 30.0, 55.0]]], dtype=torch.float64)
    out = repair_finals(s2, f2, 2, cell, altitude_m=(30.0, 90.0))
    assert out[0, :, :2].tolist() == f2[0, :, :2].tolist()
    assert float(out[0, 1, 2] - out[0, 0, 2]) == pytest.approx(20.0, abs=0.05)
    # random 3-D plans: feasible, in the cell and the band
    s3 = torch.cat([starts, 30.0 + 60.0 * torch.rand(32, 4, 1, generator=g, dtype=torch.float64)], -1)
    f3 = torch.cat([finals, 30.0 + 15.0 * torch.rand(32, 4, 1, generator=g, dtype=torch.float64)], -1)
    fixed = repair_finals(s3, f3, rule, cell, altitude_m=(30.0, 45.0))
    ok_starts = ~check_collisions(s3.unsqueeze(-3), 2).violated  # the fallback needs separated starts
    rep = check_collisions(interpolate(s3, fixed), rule)
    assert int(ok_starts.sum()) >= 8 and bool(check_collisions(interpolate(s3, f3), rule).violated[ok_starts].any())
    assert not bool(rep.violated[ok_starts].any())
    assert bool(cell.contains(fixed[..., :2]).all()) and bool(((fixed[..., 2] >= 30.0) & (fixed[..., 2] <= 45.0)).all())
    with pytest.raises(ValueError, match="altitude_m"):
        repair_finals(s3, f3, rule, cell)  # 3-D finals need the band


def test_pairwise_distances_and_closest_approach_by_hand():
    """A 3-4-5 triangle; two UAVs crossing: (0, 0) -> (10, 10) and (10, 0) -> (0, 10) meet at
    (5, 5) halfway; a UAV is at distance 0 from itself (the diagonal)."""
    p = torch.tensor([[[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]]], dtype=torch.float64)
    d = pairwise_distances(p)
    assert d.tolist() == [[[0.0, 3.0, 5.0], [3.0, 0.0, 4.0], [5.0, 4.0, 0.0]]]
    a = torch.tensor([[0.0, 0.0], [10.0, 0.0], [0.0, 30.0]], dtype=torch.float64)
    b = torch.tensor([[10.0, 10.0], [0.0, 10.0], [0.0, 40.0]], dtype=torch.float64)
    ca = closest_approach(a, b)
    assert ca[0, 1].item() == pytest.approx(0.0, abs=1e-12) and ca[1, 0].item() == pytest.approx(0.0, abs=1e-12)
    assert torch.diagonal(ca).tolist() == [0.0, 0.0, 0.0]
    # UAV 2 moves from (0, 30) to (0, 40), UAV 0 from (0, 0) to (10, 10): their offset goes from
    # (0, 30) to (-10, 30) and only grows, so the closest approach is at the start, 30 m
    assert ca[0, 2].item() == pytest.approx(30.0, rel=1e-12)
    # a pair that passes at 5 m mid-segment: offset (-10, 5) -> (10, 5), closest at s = 1/2
    assert closest_approach(
        torch.tensor([[0.0, 0.0], [10.0, 5.0]], dtype=torch.float64),
        torch.tensor([[0.0, 0.0], [-10.0, 5.0]], dtype=torch.float64),
    )[0, 1].item() == pytest.approx(5.0, rel=1e-12)
    assert torch.equal(ca, ca.T)


def test_rotation_keeps_float64_and_the_adaptive_frame_refuses_an_undefined_direction():
    pts = torch.tensor([[1.0, 0.0], [0.0, 2.0]], dtype=torch.float64)
    r = rotate(pts, 30.0, (0.0, 0.0))
    c, s = math.cos(math.radians(30.0)), math.sin(math.radians(30.0))
    assert r.dtype == torch.float64
    torch.testing.assert_close(r, torch.tensor([[c, s], [-2 * s, 2 * c]], dtype=torch.float64), rtol=0, atol=1e-15)
    r2 = rotate(pts, 90.0, (1.0, 1.0))  # about (1, 1): (1, 0) -> (2, 1), (0, 2) -> (0, 0)
    torch.testing.assert_close(r2, torch.tensor([[2.0, 1.0], [0.0, 0.0]], dtype=torch.float64), rtol=0, atol=1e-14)
    starts = torch.tensor([[[0.0, 0.0], [2.0, 0.0]], [[0.0, 0.0], [0.0, 2.0]]], dtype=torch.float64)
    undefined = "^target coincides with the swarm's centre of mass: the direction is undefined$"
    with pytest.raises(ValueError, match=undefined):
        AdaptiveFrame.from_target(starts, torch.tensor([[5.0, 0.0], [0.0, 1.0]], dtype=torch.float64))
    with pytest.raises(ValueError, match=r"^starts must have shape \[\.\.\., N, 2\], got \(2,\)$"):
        AdaptiveFrame.from_target(torch.zeros(2), torch.zeros(2))
    frame = AdaptiveFrame.from_target(starts, torch.tensor([[1.0, 5.0], [0.0, -9.0]], dtype=torch.float64))
    assert frame.angle_deg.dtype == torch.float64
    assert frame.angle_deg.tolist() == pytest.approx([90.0, -90.0])  # the bearing of each target


def test_limit_steps_clips_each_step_along_its_direction_and_speed_excess_sums_the_overshoot():
    # one UAV: steps of 30 m east, 10 m north, then 40 m back west, under a 20 m limit
    traj = torch.tensor([[0.0, 0.0], [30.0, 0.0], [30.0, 10.0], [-10.0, 10.0]], dtype=torch.float64).view(4, 1, 2)
    assert float(speed_excess(traj, 20.0)) == pytest.approx(10.0 + 0.0 + 20.0)
    out = limit_steps(traj, 20.0)
    # t1 clipped to 20 m east; t2 heads from (20, 0) toward (30, 10): sqrt(200) < 20, kept;
    # t3 heads from (30, 10) toward (-10, 10): 40 m west, clipped to 20 m
    want = torch.tensor([[0.0, 0.0], [20.0, 0.0], [30.0, 10.0], [10.0, 10.0]], dtype=torch.float64).view(4, 1, 2)
    torch.testing.assert_close(out, want)
    assert float(speed_excess(out, 20.0)) == 0.0 and torch.equal(out[0], traj[0])
    # batched over leading dims and UAVs: each clipped on its own; a trajectory within the limit is kept
    both = torch.stack([traj, traj * 0.1], 0).expand(2, 4, 1, 2).reshape(2, 4, 1, 2)
    got = limit_steps(torch.cat([both, both.flip(-1)], -2), 20.0)
    torch.testing.assert_close(got[0, :, 0], want[:, 0])
    torch.testing.assert_close(got[1, :, 0], traj[:, 0] * 0.1)
    torch.testing.assert_close(got[0, :, 1], want[:, 0].flip(-1))
    assert speed_excess(got, 20.0).shape == (2,)


# -- the boundaries and the closed forms, one test per kind of bug ----------------------------------
def test_cells_sample_from_the_given_generator_and_clip_in_the_points_dtype():
    c = Cell(0.0, 60.1, 0.0, 60.1)  # 60.1 is no float32 number
    a = c.sample(5, generator=torch.Generator().manual_seed(3), dtype=torch.float64)
    b = c.sample(5, generator=torch.Generator().manual_seed(3), dtype=torch.float64)
    assert torch.equal(a, b) and a.dtype == torch.float64
    clipped = c.clip(torch.tensor([[100.0, -5.0]], dtype=torch.float64))
    assert clipped.tolist() == [[60.1, 0.0]]


def test_separated_formations_refuse_no_points_and_pack_densely():
    from uavswarm.physics.geometry import sample_separated_box

    with pytest.raises(ValueError, match=r"sample_separated needs ints k >= 0 and n >= 1, got k=3, n=0"):
        sample_separated_box(3, 0, (0.0, 0.0), (60.0, 60.0), 20.0)
    # 6 UAVs 20 m apart in 60 x 60 m: a small acceptance, so the sampler adapts over many rounds
    f = sample_separated_box(40, 6, (0.0, 0.0), (60.0, 60.0), 20.0, generator=torch.Generator().manual_seed(0))
    d = torch.cdist(f, f) + torch.eye(6) * 1e9
    assert f.shape == (40, 6, 2) and d.amin() >= 20.0 and f.min() >= 0.0 and f.max() <= 60.0


def test_geometry_refusals_name_the_numbers():
    with pytest.raises(ValueError, match="GeometryConfig needs timeslot_s > 0 and max_speed_mps > 0, got 2.23, 0"):
        GeometryConfig(max_speed_mps=0)
    with pytest.raises(
        ValueError,
        match=r"the corridor shifts by corridor_shift_m = 300.0 m per epoch, but 5 timeslots of 2.23 s at "
        r"max_speed_mps = 20.0 reach 223 m; max_speed_mps must be at least 26.91",
    ):
        GeometryConfig(corridor_shift_m=300.0).check_reachable()


def test_the_geometry_for_a_larger_swarm_by_hand():
    g = GeometryConfig().for_swarm(16)  # k = sqrt(16 / 4) = 2 about the start cell's corner (0, 0)
    assert g.start_cell == Cell(0.0, 120.0, 0.0, 120.0)
    assert g.target_cell == Cell(120.0, 240.0, 0.0, 120.0)
    assert g.corridor_shift_m == 120.0


def test_a_rule_1_report_says_rule_1():
    r = check_collisions(torch.zeros(6, 4, 2), 1)
    assert r.rule == 1 and not bool(r.violated) and r.min_distance.item() == math.inf


def test_sequential_starts_place_dense_swarms_that_rejection_cannot():
    """Random sequential addition: 16 UAVs 20 m apart in the 8-UAV world's 120 x 120 m cell (exact
    joint rejection gives up), every pair >= 20 m, reproducible with the generator; a box with no
    room raises, naming the point that found none."""
    from uavswarm.physics.geometry import START_SAMPLERS, sample_separated_box, sample_sequential_box
    from uavswarm.problems.worlds import WorldConfig

    assert set(START_SAMPLERS) == {"uniform", "sequential"}
    with pytest.raises(ValueError, match="could not place 16 points"):
        sample_separated_box(8, 16, (0.0, 0.0), (120.0, 120.0), 20.0, generator=torch.Generator().manual_seed(0))
    a = sample_sequential_box(200, 16, (0.0, 0.0), (120.0, 120.0), 20.0, generator=torch.Generator().manual_seed(0))
    b = sample_sequential_box(200, 16, (0.0, 0.0), (120.0, 120.0), 20.0, generator=torch.Generator().manual_seed(0))
    assert torch.equal(a, b) and a.shape == (200, 16, 2)
    d = torch.cdist(a.double(), a.double()) + torch.eye(16, dtype=torch.float64) * 1e3
    assert d.min() >= 20.0 and a.min() >= 0.0 and a.max() <= 120.0
    assert a[:, 0].std(0).min() > 25.0  # the first point is uniform over the cell (std 34.6 m)
    with pytest.raises(ValueError, match=r"could not place 10 points 20.0 m apart .*: point \d+ found no room"):
        sample_sequential_box(4, 10, (0.0, 0.0), (40.0, 40.0), 20.0, generator=torch.Generator().manual_seed(0))
    w = WorldConfig(n_uavs=16, start_sampler="sequential")
    starts, *_ = w.draw(50, w.geometry(), 20.0, generator=torch.Generator().manual_seed(1))
    assert starts.shape == (50, 16, 2) and w.to_dict()["start_sampler"] == "sequential"
    assert "start_sampler" not in WorldConfig().to_dict()  # the default: the keys made before it stay
    with pytest.raises(ValueError, match="start_sampler: expected one of"):
        WorldConfig(start_sampler="grid")


@pytest.mark.parametrize("n", [12, 13, 40])
def test_pair_differences_of_large_swarms_are_each_pairs_own_subtraction(n):
    """Past 12 UAVs the pair differences are gathered rather than stacked column by column; either
    way each pair's entry is that pair's one subtraction (b minus a, in triu order), bit for bit,
    so the checks' distances do not depend on the swarm's size. The continuous rule-3 distances
    then match a per-pair loop of the closed form exactly."""
    from uavswarm.physics.geometry.collisions import _pair_diff_xy, pair_index

    g = torch.Generator().manual_seed(n)
    traj = torch.rand(7, 3, n, 2, generator=g, dtype=torch.float64) * 200.0
    a, b = pair_index(n, "cpu")
    dx, dy = _pair_diff_xy(traj)
    assert torch.equal(dx, traj[..., b, 0] - traj[..., a, 0]) and torch.equal(dy, traj[..., b, 1] - traj[..., a, 1])
    rows = check_collisions(traj, 3, 20.0).pair_rows
    for p, (i, j) in enumerate(zip(a.tolist(), b.tolist())):
        r = traj[:, :, j] - traj[:, :, i]  # [7, T, 2]
        r0, v = r[:, :-1], r[:, 1:] - r[:, :-1]
        s = (-(r0 * v).sum(-1) / (v * v).sum(-1).clamp_min(1e-30)).clamp(0.0, 1.0)
        closest = torch.linalg.vector_norm(r0 + s.unsqueeze(-1) * v, dim=-1).amin(-1)
        assert torch.allclose(rows[:, p], closest, rtol=1e-12, atol=1e-9)
