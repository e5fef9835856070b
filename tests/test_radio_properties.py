import itertools
import math

import pytest
import torch

from benchmarks import reference
from uavswarm import RadioConfig, epoch_fitness, link_metrics, nulls_toward
from uavswarm.physics.radio import draw_shadowing

PRESETS = ["standard", "released"]


def scene(batch, n=4, dtype=torch.float64, seed=0):
    g = torch.Generator().manual_seed(seed)
    pos = torch.rand(batch, n, 2, generator=g, dtype=dtype) * 60
    nulls = torch.rand(batch, n, generator=g, dtype=dtype) * 360 - 180
    jam = torch.stack([torch.rand(batch, generator=g, dtype=dtype) * 120, torch.full((batch,), 500.0, dtype=dtype)], -1)
    return pos, nulls, jam


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("links", ["routed", "all"])
def test_matches_per_sample_reference(preset, links):
    cfg = RadioConfig.preset(preset)
    pos, nulls, jam = scene(64, seed=1)
    m = link_metrics(pos, nulls, jam, cfg, links)
    for b in range(64):
        cap, used, c_avg, c_min, fit = reference.link_metrics(
            pos[b].tolist(), nulls[b].tolist(), jam[b].tolist(), cfg, links
        )
        assert torch.allclose(m.capacity[b], torch.tensor(cap, dtype=torch.float64), rtol=1e-10, atol=0)
        assert m.used[b].tolist() == used
        assert m.fitness[b].item() == pytest.approx(fit, rel=1e-10)


def brute_force_routed(w):
    """Every simple path of every ordered pair; mark the edges of each pair's cheapest one."""
    n = len(w)
    used = [[False] * n for _ in range(n)]
    for s, t in itertools.permutations(range(n), 2):
        others = [v for v in range(n) if v not in (s, t)]
        best, best_path = math.inf, None
        for k in range(len(others) + 1):
            for mid in itertools.permutations(others, k):
                path = (s, *mid, t)
                cost = sum(w[a][b] for a, b in zip(path, path[1:]))
                if cost < best:
                    best, best_path = cost, path
        for a, b in zip(best_path, best_path[1:]):
            used[a][b] = used[b][a] = True
    return used


@pytest.mark.parametrize("n", [2, 3, 4, 5, 6])
def test_routed_mask_equals_path_enumeration(n):
    pos, nulls, jam = scene(40, n=n, seed=n)
    pos = pos * 3  # spread out: more multi-hop routes
    m = link_metrics(pos, nulls, jam, RadioConfig.preset("standard"))
    n_multi_hop = 0
    for b in range(40):
        c = m.capacity[b].tolist()
        w = [[1 / c[i][j] if i != j else 0.0 for j in range(n)] for i in range(n)]
        expected = brute_force_routed(w)
        assert m.used[b].tolist() == expected
        n_multi_hop += sum(not expected[i][j] for i in range(n) for j in range(n) if i != j) > 0
    if n >= 4:
        assert n_multi_hop > 0  # the cases really exercise multi-hop routes


@pytest.mark.parametrize("preset", PRESETS)
def test_rotation_and_translation_invariance(preset):
    cfg = RadioConfig.preset(preset)
    pos, nulls, jam = scene(200, seed=2)
    a = math.radians(37.0)
    rot = torch.tensor([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]], dtype=torch.float64)
    shift = torch.tensor([-250.0, 1234.5], dtype=torch.float64)
    m0 = link_metrics(pos, nulls, jam, cfg)
    m1 = link_metrics(pos @ rot.T + shift, nulls + 37.0, jam @ rot.T + shift, cfg)
    assert torch.allclose(m0.capacity, m1.capacity, rtol=1e-9, atol=0)
    assert torch.equal(m0.used, m1.used)
    assert torch.allclose(m0.fitness, m1.fitness, rtol=1e-9)


@pytest.mark.parametrize("preset", PRESETS)
def test_permuting_uavs_permutes_capacities(preset):
    cfg = RadioConfig.preset(preset)
    pos, nulls, jam = scene(100, seed=3)
    perm = torch.tensor([2, 0, 3, 1])
    m0 = link_metrics(pos, nulls, jam, cfg)
    m1 = link_metrics(pos[:, perm], nulls[:, perm], jam, cfg)
    assert torch.allclose(m1.capacity, m0.capacity[:, perm][:, :, perm], rtol=1e-12, atol=0)
    assert torch.equal(m1.used, m0.used[:, perm][:, :, perm])
    assert torch.allclose(m1.fitness, m0.fitness, rtol=1e-12)


@pytest.mark.parametrize("preset", PRESETS)
def test_float32_agrees_with_float64(preset):
    cfg = RadioConfig.preset(preset)
    pos, nulls, jam = scene(2000, seed=4)
    m64 = link_metrics(pos, nulls, jam, cfg)
    m32 = link_metrics(pos.float(), nulls.float(), jam.float(), cfg)
    assert m32.fitness.dtype == torch.float32 and m64.fitness.dtype == torch.float64
    assert torch.allclose(m32.fitness.double(), m64.fitness, rtol=1e-4)
    assert torch.allclose(m32.capacity.double(), m64.capacity, rtol=1e-4, atol=0)
    # the routed set may differ only on near-ties; on random scenes there are essentially none
    assert (m32.used != m64.used).flatten(1).any(1).float().mean() < 0.002
    # dtype on request
    assert (
        link_metrics(pos.float(), nulls.float(), jam.float(), cfg, dtype=torch.float64).fitness.dtype == torch.float64
    )


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_results_do_not_depend_on_batch_size(dtype):
    cfg = RadioConfig.preset("standard")
    pos, nulls, jam = scene(1000, dtype=dtype, seed=5)
    # Equal up to rounding: torch's vectorised math (SLEEF) and its scalar loop for the last
    # few elements of a buffer differ by an ulp or two, and which elements are "last" depends
    # on the buffer length. Nothing else (no reduction across samples) depends on the batch.
    rtol = 1e-5 if dtype == torch.float32 else 1e-13
    full = link_metrics(pos, nulls, jam, cfg)
    chunked = link_metrics(pos, nulls, jam, cfg, chunk_size=97)
    assert torch.allclose(full.fitness, chunked.fitness, rtol=rtol, atol=0)
    assert torch.allclose(full.capacity, chunked.capacity, rtol=rtol, atol=0)
    assert torch.equal(full.used, chunked.used)
    for b in (0, 17, 999):
        one = link_metrics(pos[b], nulls[b], jam[b], cfg)
        assert one.fitness.shape == ()
        assert torch.allclose(one.fitness, full.fitness[b], rtol=rtol, atol=0)
        assert torch.equal(one.used, full.used[b])


def test_broadcasting_of_leading_dims():
    cfg = RadioConfig.preset("standard")
    pos, nulls, _ = scene(12, seed=6)
    jam = torch.tensor([40.0, 500.0], dtype=torch.float64)
    m = link_metrics(pos.view(3, 4, 4, 2), nulls.view(3, 4, 4), jam, cfg)  # one jammer for the whole batch
    ref = link_metrics(pos, nulls, jam.expand(12, 2), cfg)
    assert m.fitness.shape == (3, 4) and m.capacity.shape == (3, 4, 4, 4) and m.interference_dbm.shape == (3, 4, 4)
    assert torch.equal(m.fitness.reshape(12), ref.fitness)
    # the same formation against 5 jammer positions: [1, N, 2] x [5, 2]
    jams = torch.stack([torch.linspace(0, 120, 5), torch.full((5,), 500.0)], -1).double()
    m5 = link_metrics(pos[:1], nulls[:1], jams, cfg)
    assert m5.fitness.shape == (5,)
    assert m5.fitness[2].item() == pytest.approx(link_metrics(pos[0], nulls[0], jams[2], cfg).fitness.item(), rel=1e-12)


def test_several_jammers_sum_their_power():
    cfg = RadioConfig.preset("standard")
    pos, nulls, jam = scene(50, seed=7)
    one = link_metrics(pos, nulls, jam, cfg)
    as_multi = link_metrics(pos, nulls, jam.unsqueeze(-2), cfg, multi_jammer=True)
    assert torch.allclose(one.capacity, as_multi.capacity, rtol=1e-12)
    twice = link_metrics(pos, nulls, torch.stack([jam, jam], -2), cfg, multi_jammer=True)
    assert torch.allclose(twice.interference_dbm, one.interference_dbm + 10 * math.log10(2), atol=1e-9)
    far = torch.tensor([[1e6, 1e6]], dtype=torch.float64).expand(50, 1, 2)
    plus_far = link_metrics(pos, nulls, torch.cat([jam.unsqueeze(-2), far], -2), cfg, multi_jammer=True)
    assert torch.all(plus_far.fitness <= one.fitness) and torch.allclose(plus_far.fitness, one.fitness, rtol=1e-3)


def test_all_links_mode_counts_every_directed_link():
    cfg = RadioConfig.preset("standard")
    pos, nulls, jam = scene(30, seed=8)
    m = link_metrics(pos, nulls, jam, cfg, links="all")
    eye = torch.eye(4, dtype=torch.bool)
    assert torch.equal(m.used, (~eye).expand(30, 4, 4))
    c = m.capacity.masked_select(~eye.expand(30, 4, 4)).view(30, 12)
    assert torch.allclose(m.c_avg, c.mean(1)) and torch.equal(m.c_min, c.amin(1))
    routed = link_metrics(pos, nulls, jam, cfg)
    assert torch.all(routed.c_min >= m.c_min)  # the routed set is a subset of all links


def test_epoch_fitness_is_the_mean_over_timeslots():
    cfg = RadioConfig.preset("standard")
    g = torch.Generator().manual_seed(9)
    traj = torch.rand(7, 6, 4, 2, generator=g, dtype=torch.float64) * 60
    jam = torch.tensor([[30.0, 500.0]], dtype=torch.float64).expand(7, 2)
    e = epoch_fitness(traj, "jammer", jam, cfg)
    per_t = [link_metrics(traj[:, t], nulls_toward(traj[:, t], jam), jam, cfg) for t in range(6)]
    assert torch.allclose(e.fitness, torch.stack([m.fitness for m in per_t], -1).mean(-1), rtol=1e-12)
    assert torch.allclose(e.c_min, torch.stack([m.c_min for m in per_t], -1).mean(-1), rtol=1e-12)
    assert e.fitness_t.shape == (7, 6)
    # per-timeslot nulls given explicitly give the same; a fixed null [N] broadcasts over timeslots
    nulls = nulls_toward(traj, jam.unsqueeze(-2))
    assert torch.allclose(epoch_fitness(traj, nulls, jam, cfg).fitness, e.fitness, rtol=1e-12)
    fixed = torch.tensor([10.0, 20.0, 30.0, 40.0], dtype=torch.float64)
    e_fixed = epoch_fitness(traj, fixed, jam, cfg)
    manual = torch.stack([link_metrics(traj[:, t], fixed, jam, cfg).fitness for t in range(6)], -1).mean(-1)
    assert torch.allclose(e_fixed.fitness, manual, rtol=1e-12)


def test_null_toward_the_jammer_hits_the_pattern_floor():
    pos = torch.tensor([[0.0, 0.0], [30.0, 40.0]], dtype=torch.float64)
    jam = torch.tensor([0.0, 500.0], dtype=torch.float64)
    nulls = nulls_toward(pos, jam)
    assert nulls[0].item() == pytest.approx(90.0)
    assert nulls[1].item() == pytest.approx(math.degrees(math.atan2(460, -30)))


def test_shadowing_is_reproducible_and_enters_as_a_loss():
    cfg = RadioConfig.preset("standard", shadowing_sigma_db=6.0)
    pos, nulls, jam = scene(20, seed=10)
    with pytest.raises(ValueError, match="shadowing_sigma_db = 6.0 > 0 needs generator"):
        link_metrics(pos, nulls, jam, cfg)
    a = link_metrics(pos, nulls, jam, cfg, generator=torch.Generator().manual_seed(1))
    b = link_metrics(pos, nulls, jam, cfg, generator=torch.Generator().manual_seed(1))
    assert torch.equal(a.capacity, b.capacity)
    # a draw of +x dB on UAV link i -> j lowers its SINR by exactly x dB
    s_u, s_j = draw_shadowing((20,), 4, cfg, torch.Generator().manual_seed(2), dtype=torch.float64)
    s_j = torch.zeros_like(s_j)
    plain = link_metrics(pos, nulls, jam, cfg.replace(shadowing_sigma_db=0.0))
    shadowed = link_metrics(pos, nulls, jam, cfg, shadowing=(s_u, s_j))
    off = ~torch.eye(4, dtype=torch.bool)
    sinr = lambda m: 10 * torch.log10(torch.expm1(m.capacity * math.log(2) / 20e6))  # noqa: E731
    assert torch.allclose((sinr(plain) - sinr(shadowed))[:, off], s_u[:, off], atol=1e-6)
    # either draw of the wrong shape is refused, naming both shapes
    for bad in ((s_u[:, :3], torch.zeros(20, 1, 4)), (s_u, torch.zeros(20, 2, 4))):
        with pytest.raises(ValueError, match=r"shadowing must be \(\[\.\.\., 4, 4\], \[\.\.\., 1, 4\]\)"):
            link_metrics(pos, nulls, jam, cfg, shadowing=bad)


def test_nulls_with_their_own_batch_dims_broadcast_over_one_formation():
    # one formation, three sets of nulls [3, N]: three results, each that of its nulls alone
    cfg = RadioConfig.preset("standard")
    pos, nulls, jam = scene(3, seed=12)
    m = link_metrics(pos[0], nulls, jam[0], cfg)
    assert m.fitness.shape == (3,)
    for i in range(3):
        assert m.fitness[i].item() == pytest.approx(
            link_metrics(pos[0], nulls[i], jam[0], cfg).fitness.item(), rel=1e-12
        )


def test_metrics_without_links_refuse_the_per_link_outputs_by_name():
    pos, nulls, jam = scene(2, seed=13)
    m = link_metrics(pos, nulls, jam, RadioConfig.preset("standard"), keep_links=False)
    assert m.fitness.shape == (2,)
    for name in ("capacity", "capacity_links", "used", "interference_dbm"):
        with pytest.raises(ValueError, match="this LinkMetrics was computed with keep_links=False: only c_avg"):
            getattr(m, name)
    assert RadioConfig.from_dict("released") == RadioConfig.preset("released")
    assert RadioConfig.from_dict("standard") == RadioConfig.preset("standard")


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")
def test_cuda_matches_cpu():
    cfg = RadioConfig.preset("standard")
    pos, nulls, jam = scene(5000, dtype=torch.float32, seed=11)
    cpu = link_metrics(pos, nulls, jam, cfg)
    gpu = link_metrics(pos.cuda(), nulls.cuda(), jam.cuda(), cfg)
    assert gpu.fitness.device.type == "cuda"
    assert torch.allclose(gpu.fitness.cpu(), cpu.fitness, rtol=1e-4)
    assert (gpu.used.cpu() != cpu.used).flatten(1).any(1).float().mean() < 0.002


def test_compiled_kernel_agrees_with_eager():
    from uavswarm.physics import radio

    cfg = RadioConfig.preset("released")
    pos, nulls, jam = scene(3000, dtype=torch.float32, seed=12)
    eager = link_metrics(pos, nulls, jam, cfg)
    radio.set_compile(True)
    try:
        assert radio.compile_enabled()
        comp = link_metrics(pos, nulls, jam, cfg, chunk_size=2048)  # two chunks, the second padded
    finally:
        radio.set_compile(False)
    assert torch.allclose(comp.fitness, eager.fitness, rtol=1e-4)
    assert torch.allclose(comp.capacity, eager.capacity, rtol=1e-4, atol=0)
    assert (comp.used != eager.used).flatten(1).any(1).float().mean() < 0.002


def test_capacity_links_are_the_off_diagonal_of_the_matrix():
    pos, nulls, jam = scene(50, n=5, seed=4)
    m = link_metrics(pos.view(5, 10, 5, 2), nulls.view(5, 10, 5), jam.view(5, 10, 2))
    off = ~torch.eye(5, dtype=torch.bool)
    assert m.capacity_links.shape == (5, 10, 20)
    assert torch.equal(m.capacity_links, m.capacity[..., off])
    assert torch.equal(m.capacity_links[2, 3, 5], m.capacity[2, 3, 1, 2])  # (0,1)..(0,4), (1,0), then 1 -> 2
    with pytest.raises(ValueError, match="keep_links=False"):
        link_metrics(pos, nulls, jam, keep_links=False).capacity_links  # noqa: B018 - reading it must raise
