"""Swarms beyond the paper's 4 UAVs: the tensorized kernel (from radio.kernels.DENSE_FROM_N UAVs)
against the unrolled one, the per-sample reference, the plain all-links baseline and autograd."""

import pytest
import torch

from benchmarks import reference
from uavswarm import RadioConfig, link_metrics
from uavswarm.physics import radio
from uavswarm.physics.radio import draw_shadowing, kernels
from uavswarm.physics.radio.kernels import kernel_dense, kernel_unrolled

PRESETS = ["standard", "released"]


def swarm(batch, n, seed=0, dtype=torch.float64, spread=60.0):
    g = torch.Generator().manual_seed(seed)
    pos = torch.rand(batch, n, 2, generator=g, dtype=dtype) * spread
    nulls = torch.rand(batch, n, generator=g, dtype=dtype) * 360 - 180
    jam = torch.stack(
        [torch.rand(batch, generator=g, dtype=dtype) * 2 * spread, torch.full((batch,), 500.0, dtype=dtype)], -1
    )
    return pos, nulls, jam


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("n", [2, 3, 5, 8, 16])
def test_the_tensorized_kernel_equals_the_unrolled_one(preset, n):
    cfg = RadioConfig.preset(preset)
    g = torch.Generator().manual_seed(n)
    b = 100
    x, y = (torch.rand(n, b, generator=g, dtype=torch.float64) * 90 for _ in range(2))
    th = torch.rand(n, b, generator=g, dtype=torch.float64) * 360
    jx = torch.rand(3, b, generator=g, dtype=torch.float64) * 300
    jy = torch.full((3, b), 500.0, dtype=torch.float64)
    p = n * (n - 1) // 2
    su, sj = (
        torch.randn(2 * p, b, generator=g, dtype=torch.float64),
        torch.randn(3, n, b, generator=g, dtype=torch.float64),
    )
    for routed in (True, False):
        for args in ((x, y, None, jx[:1], jy[:1], None, None), (x, y, th, jx, jy, su, sj)):
            for keep in (True, False) if routed else (True,):
                want = kernel_unrolled(*args[:5], cfg, routed, args[5], args[6], keep)
                got = kernel_dense(*args[:5], cfg, routed, args[5], args[6], keep)
                for w, v in zip(want, got):
                    if w is None:
                        assert v is None
                    else:
                        torch.testing.assert_close(v, w, rtol=1e-12, atol=0.0)


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("n", [8, 16, 20])
def test_large_swarms_match_the_per_sample_reference(preset, n):
    cfg = RadioConfig.preset(preset)
    pos, nulls, jam = swarm(6, n, seed=n, spread=120.0)  # spread out: multi-hop routes
    m = link_metrics(pos, nulls, jam, cfg)
    assert (n >= kernels.DENSE_FROM_N) == (kernels.kernel_for(n) is kernel_dense)
    n_multi_hop = 0
    for b in range(6):
        cap, used, c_avg, c_min, fit = reference.link_metrics(pos[b].tolist(), nulls[b].tolist(), jam[b].tolist(), cfg)
        torch.testing.assert_close(m.capacity[b], torch.tensor(cap, dtype=torch.float64), rtol=1e-10, atol=0.0)
        assert m.used[b].tolist() == used
        assert m.fitness[b].item() == pytest.approx(fit, rel=1e-10)
        n_multi_hop += sum(not used[i][j] for i in range(n) for j in range(n) if i != j) > 0
    assert n_multi_hop > 0


def test_64_uavs_in_float32_chunks_agree_with_float64_and_the_reference():
    cfg = RadioConfig.preset("standard")
    pos, nulls, jam = swarm(30, 64, seed=3, spread=240.0)
    m64 = link_metrics(pos, nulls, jam, cfg, chunk_size=7)  # several chunks, a ragged last one
    m32 = link_metrics(pos.float(), nulls.float(), jam.float(), cfg)
    torch.testing.assert_close(m32.fitness.double(), m64.fitness, rtol=2e-4, atol=0.0)
    cap, used, _, _, fit = reference.link_metrics(pos[5].tolist(), nulls[5].tolist(), jam[5].tolist(), cfg)
    assert m64.used[5].tolist() == used and m64.fitness[5].item() == pytest.approx(fit, rel=1e-10)


@pytest.mark.parametrize("preset", PRESETS)
def test_the_plain_baseline_of_the_scaling_benchmark_is_the_model(preset):
    cfg = RadioConfig.preset(preset)
    for n in (4, 33):
        pos, nulls, jam = swarm(20, n, seed=n)
        cap, c_avg, c_min, fit = reference.plain_all_links(pos, nulls, jam, cfg)
        m = link_metrics(pos, nulls, jam, cfg, "all")
        torch.testing.assert_close(cap, m.capacity, rtol=1e-10, atol=0.0)
        torch.testing.assert_close(fit, m.fitness, rtol=1e-10, atol=0.0)


def test_permuting_uavs_of_a_large_swarm_permutes_its_links():
    cfg = RadioConfig.preset("standard")
    pos, nulls, jam = swarm(10, 24, seed=5)
    perm = torch.randperm(24, generator=torch.Generator().manual_seed(1))
    a = link_metrics(pos, nulls, jam, cfg)
    b = link_metrics(pos[:, perm], nulls[:, perm], jam, cfg)
    torch.testing.assert_close(b.capacity, a.capacity[:, perm][:, :, perm], rtol=1e-12, atol=0.0)
    assert torch.equal(b.used, a.used[:, perm][:, :, perm])
    torch.testing.assert_close(b.fitness, a.fitness, rtol=1e-12, atol=0.0)


def test_large_swarm_shadowing_and_gradients():
    cfg = RadioConfig.preset("standard", shadowing_sigma_db=4.0)
    pos, nulls, jam = swarm(3, 16, seed=9)
    sh = draw_shadowing((3,), 16, cfg, torch.Generator().manual_seed(0), dtype=torch.float64)
    m = link_metrics(pos, nulls, jam, cfg, shadowing=sh)
    ref = reference.link_metrics(pos[0].tolist(), nulls[0].tolist(), jam[0].tolist(), RadioConfig.preset("standard"))
    assert not torch.allclose(m.capacity[0], torch.tensor(ref[0], dtype=torch.float64))  # the draws enter
    plain = RadioConfig.preset("standard")
    p = pos[:1].clone().requires_grad_(True)
    t = nulls[:1].clone().requires_grad_(True)
    assert torch.autograd.gradcheck(
        lambda q, u: torch.log(link_metrics(q, u, jam[:1], plain).fitness), (p, t), eps=1e-6, atol=1e-5, rtol=1e-4
    )


@pytest.mark.slow
def test_the_compiled_tensorized_kernel_agrees_with_eager():
    """torch.compile of the large-swarm path (about 20 s of compilation: a slow test)."""
    cfg = RadioConfig.preset("standard")
    pos, nulls, jam = swarm(3000, 16, seed=2, dtype=torch.float32, spread=120.0)
    eager = link_metrics(pos, nulls, jam, cfg)
    radio.set_compile(True)
    try:
        comp = link_metrics(pos, nulls, jam, cfg)
    finally:
        radio.set_compile(False)
    torch.testing.assert_close(comp.fitness, eager.fitness, rtol=1e-4, atol=0.0)
    assert (comp.used != eager.used).flatten(1).any(1).float().mean() < 0.002


@pytest.mark.parametrize("rule", [1, 2, 3])
def test_the_planners_take_eight_uavs(rule):
    """The GA and CMA-ES genes follow N: 8 UAVs on distinct start-grid points (20 m apart), both
    planners feasible and never below the formation-keeping plan they start from."""
    from uavswarm.physics.geometry import GeometryConfig, keep_formation
    from uavswarm.planners.cmaes import CMAESConfig
    from uavswarm.planners.ga import GAConfig
    from uavswarm.planners.optimize import HybridConfig
    from uavswarm.planners.scenarios import progressing
    from uavswarm.problems.epoch import EpochProblem, score_finals

    g = torch.Generator().manual_seed(rule)
    geo = GeometryConfig()
    grid = geo.start_cell.grid(4)
    starts = torch.stack([grid[torch.randperm(16, generator=g)[:8]] for _ in range(3)])
    prob = EpochProblem(starts, torch.tensor([[30.0, 500.0], [60.0, 500.0], [500.0, 30.0]]), rule)
    kept = score_finals(prob, keep_formation(starts, prob.target_cell, geo.corridor_shift_m)).fitness
    for cfg in (
        GAConfig(population=30, generations=8),
        HybridConfig(stages=(GAConfig(population=30, generations=3), CMAESConfig(budget=400, restarts="none"))),
    ):
        sol = progressing(prob, cfg, generator=g)
        assert sol.finals.shape == (3, 8, 2) and bool(sol.score.feasible.all())
        assert bool((sol.score.fitness >= kept * (1 - 1e-5)).all())
