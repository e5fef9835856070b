"""Adaptive array antennas: the array factor against its closed form, the projected beam and its
nulls, the kernel against an independent per-sample reference (numpy projection matrices), and
the array through the planners, the configuration and the evaluation."""

import cmath
import math

import pytest
import torch

from benchmarks import reference
from uavswarm.physics.antenna import ArrayAntenna, pattern_from_dict, pattern_to_dict
from uavswarm.physics.radio import RadioConfig, link_metrics
from uavswarm.problems.epoch import EpochProblem
from uavswarm.workflows.config import build_run_config


def _ula_af2(m, d, phi, phi0, orientation=0.0):
    """|AF|^2 of an M-element ULA steered to phi0 (conventional weights): sin^2(M psi / 2) / sin^2(psi / 2)."""
    psi = 2 * math.pi * d * (math.cos(math.radians(phi - orientation)) - math.cos(math.radians(phi0 - orientation)))
    if abs(math.sin(psi / 2)) < 1e-12:
        return float(m * m)
    return (math.sin(m * psi / 2) / math.sin(psi / 2)) ** 2


@pytest.mark.parametrize("m, d, o", [(4, 0.5, 0.0), (8, 0.5, 30.0), (3, 0.25, -70.0)])
def test_a_conventional_beam_is_the_closed_form_array_factor(m, d, o):
    arr = ArrayAntenna("ula", m, d, o, floor_db=-200.0)
    phi0 = 20.0
    w = arr.steering(torch.tensor(phi0, dtype=torch.float64))
    phis = torch.linspace(-180.0, 180.0, 721, dtype=torch.float64)
    got = arr.weight_gain_db(w, phis)
    want = torch.tensor(
        [10 * math.log10(max(_ula_af2(m, d, p, phi0, o) / m, 1e-30)) for p in phis.tolist()], dtype=torch.float64
    )
    keep = want > -60.0  # away from the exact zeros of the closed form
    assert torch.allclose(got[keep], want[keep], atol=1e-9)
    assert float(got.max()) == pytest.approx(10 * math.log10(m), abs=1e-9)  # the peak: M over isotropic


def test_the_beam_gain_does_not_depend_on_the_weights_scale_and_arrays_have_no_fixed_pattern():
    # |w^H a|^2 / |w|^2: weights of any norm, however small, give the same gains
    arr = ArrayAntenna("uca", 6, 0.5, 0.0, floor_db=-200.0)
    w = arr.steering(torch.tensor(35.0, dtype=torch.float64)) * torch.tensor(0.3 - 0.2j, dtype=torch.complex128)
    phis = torch.linspace(-180.0, 180.0, 73, dtype=torch.float64)
    ref = arr.weight_gain_db(w, phis)
    for scale in (1e-6, 1e-2, 7.0):
        torch.testing.assert_close(arr.weight_gain_db(w * scale, phis), ref, rtol=0.0, atol=1e-9)
    with pytest.raises(TypeError, match=r"an ArrayAntenna has no fixed pattern: .* use ArrayAntenna.weight_gain_db"):
        arr.gain_db(phis)

    class Unregistered:
        pass

    with pytest.raises(TypeError, match=r"is not registered in uavswarm.physics.antenna._PATTERNS"):
        pattern_to_dict(Unregistered())


def test_the_elements_sit_where_the_layout_says():
    ula = ArrayAntenna("ula", 4, 0.5)
    assert [c for xy in ula.positions() for c in xy] == pytest.approx([-0.75, 0, -0.25, 0, 0.25, 0, 0.75, 0])
    uca = torch.tensor(ArrayAntenna("uca", 6, 0.5, 15.0).positions(), dtype=torch.float64)
    assert torch.allclose(uca.mean(0), torch.zeros(2, dtype=torch.float64), atol=1e-12)
    adj = torch.linalg.vector_norm(uca - uca.roll(1, 0), dim=-1)
    assert torch.allclose(adj, torch.full((6,), 0.5, dtype=torch.float64), atol=1e-12)
    assert math.degrees(math.atan2(uca[0, 1], uca[0, 0])) == pytest.approx(15.0)


def _projected_gain(arr, phi, nulls):
    """|P a(phi)|^2 with P projecting out the steering vectors at the null bearings (explicit Gram-Schmidt in cmath)."""

    def a(t):
        return [
            cmath.exp(2j * math.pi * (px * math.cos(math.radians(t)) + py * math.sin(math.radians(t))))
            for px, py in arr.positions()
        ]

    basis = []
    for t in nulls:
        v = a(t)
        for q in basis:
            c = sum(qi.conjugate() * vi for qi, vi in zip(q, v))
            v = [vi - c * qi for qi, vi in zip(q, v)]
        nrm = math.sqrt(sum(abs(vi) ** 2 for vi in v))
        basis.append([vi / nrm for vi in v])
    r = a(phi)
    for q in basis:
        c = sum(qi.conjugate() * ri for qi, ri in zip(q, r))
        r = [ri - c * qi for qi, ri in zip(q, r)]
    return sum(abs(ri) ** 2 for ri in r)


def test_one_null_costs_the_closed_form_beam_gain():
    # one null at beta: |P a(phi)|^2 = M - |a(beta)^H a(phi)|^2 / M
    arr = ArrayAntenna("ula", 4, 0.5)
    for phi, beta in ((0.0, 90.0), (10.0, 60.0), (-120.0, 45.0)):
        a = [cmath.exp(2j * math.pi * px * math.cos(math.radians(phi))) for px, _ in arr.positions()]
        b = [cmath.exp(2j * math.pi * px * math.cos(math.radians(beta))) for px, _ in arr.positions()]
        inner = abs(sum(x.conjugate() * y for x, y in zip(b, a))) ** 2
        assert _projected_gain(arr, phi, [beta]) == pytest.approx(4 - inner / 4, abs=1e-12)
    # broadside jammer, endfire partner: orthogonal steering vectors, the full 6.02 dB and a floored null
    pos = torch.tensor([[0.0, 0.0], [50.0, 0.0]], dtype=torch.float64)
    cfg = RadioConfig.preset("standard", uav_antenna=arr)
    m = link_metrics(pos, "strongest", torch.tensor([[0.0, 500.0]], dtype=torch.float64), cfg, multi_jammer=True)
    jam_dbm = m.interference_dbm[0].item()
    ja = (
        100.0
        + cfg.jammer_antenna.gain_db(
            torch.tensor(
                abs(math.degrees(math.atan2(-500, 0)) - math.degrees(math.atan2(-500, 25))), dtype=torch.float64
            )
        ).item()
    )
    loss = 30.0 + 27.0 * math.log10(500.0)
    assert jam_dbm == pytest.approx(ja - 40.0 - loss, abs=1e-9)  # the jammer through the -40 dB floor


@pytest.mark.parametrize("preset", ["standard", "released"])
@pytest.mark.parametrize(
    "arr, n, j",
    [
        (ArrayAntenna(), 4, 1),
        (ArrayAntenna(), 5, 3),
        (ArrayAntenna(), 4, 5),
        (ArrayAntenna("uca", 6), 6, 2),
        (ArrayAntenna("ula", 2, 0.25, 40.0), 3, 2),
    ],
)
def test_the_array_kernel_matches_the_per_sample_reference(preset, arr, n, j):
    cfg = RadioConfig.preset(preset, uav_antenna=arr)
    g = torch.Generator().manual_seed(7 * n + j)
    pos = torch.rand(8, n, 2, generator=g, dtype=torch.float64) * 80.0
    jam = torch.rand(8, j, 2, generator=g, dtype=torch.float64) * 900.0 - 450.0
    m = link_metrics(pos, "strongest", jam, cfg, multi_jammer=True)
    for b in range(8):
        cap, used, c_avg, c_min, fit = reference.array_link_metrics(pos[b].tolist(), jam[b].tolist(), cfg)
        assert m.c_avg[b].item() == pytest.approx(c_avg, rel=1e-8)
        assert m.c_min[b].item() == pytest.approx(c_min, rel=1e-8)
        assert m.fitness[b].item() == pytest.approx(fit, rel=1e-7)
        assert m.used[b].tolist() == used
        assert torch.allclose(m.capacity[b], torch.tensor(cap, dtype=torch.float64), rtol=1e-8)


def test_the_array_nulls_every_jammer_the_single_null_pattern_cannot():
    """Two jammers on opposite sides: the paper's pattern nulls one, the ULA both (within its floor)."""
    g = torch.Generator().manual_seed(1)
    pos = torch.rand(64, 4, 2, generator=g, dtype=torch.float64) * 60.0
    jam = torch.tensor([[60.0, 500.0], [60.0, -440.0]], dtype=torch.float64).expand(64, 2, 2)
    paper = link_metrics(pos, "strongest", jam, RadioConfig.preset("standard"), multi_jammer=True)
    arr = link_metrics(
        pos, "strongest", jam, RadioConfig.preset("standard", uav_antenna=ArrayAntenna()), multi_jammer=True
    )
    assert bool((arr.interference_dbm < paper.interference_dbm - 10.0).all())
    better = (arr.c_min > paper.c_min).double().mean().item()
    assert better >= 0.9, better  # not always: a partner near a jammer's bearing sits in (or near) its null
    assert float(torch.log10(arr.fitness).mean() - torch.log10(paper.fitness).mean()) > 3.0


def test_gradients_flow_through_the_array_kernel():
    cfg = RadioConfig.preset("standard", uav_antenna=ArrayAntenna("uca", 4))
    pos = (torch.tensor([[[0.0, 0.0], [30.0, 5.0], [12.0, 40.0]]], dtype=torch.float64)).requires_grad_(True)
    jam = torch.tensor([[[40.0, 400.0], [-300.0, 10.0]]], dtype=torch.float64)

    def f(p):
        return torch.log(link_metrics(p, "strongest", jam, cfg, links="all", multi_jammer=True).fitness)

    assert torch.autograd.gradcheck(f, (pos,), eps=1e-6, atol=1e-5)


def test_arrays_are_stored_configured_and_refused_where_they_do_not_fit():
    arr = ArrayAntenna("uca", 6, 0.5, 10.0, -35.0)
    assert pattern_from_dict(pattern_to_dict(arr)) == arr
    cfg = RadioConfig.preset("standard", uav_antenna=arr)
    assert (
        RadioConfig.from_dict(cfg.to_dict()) == cfg
        and cfg.fingerprint() != RadioConfig.preset("standard").fingerprint()
    )
    run = build_run_config({"antenna": {"pattern": "array", "layout": "uca", "elements": 6}})
    assert run.radio.uav_antenna == ArrayAntenna("uca", 6)
    with pytest.raises(ValueError, match="ArrayAntenna.layout must be one of"):
        ArrayAntenna("planar")
    with pytest.raises(ValueError, match="ArrayAntenna.elements must be an int in"):
        ArrayAntenna(elements=1)
    pos = torch.zeros(1, 3, 2)
    pos[0, :, 0] = torch.tensor([0.0, 30.0, 60.0])
    with pytest.raises(ValueError, match="array antenna computes its own weights"):
        link_metrics(pos, torch.zeros(1, 3), torch.tensor([[0.0, 500.0]]), cfg)
    with pytest.raises(TypeError, match="no fixed pattern"):
        arr.gain_db(torch.zeros(3))
    from uavswarm.planners.scenarios import exhaustive_discrete

    prob = EpochProblem(pos[:, :, :] + torch.tensor([5.0, 5.0]), torch.tensor([[30.0, 500.0]]), 1, radio=cfg)
    with pytest.raises(ValueError, match="ArrayAntenna's gains follow each link's weights"):
        exhaustive_discrete(prob)


def test_the_paper_scene_with_an_array_from_the_configuration():
    from tests.test_entry_points import composed

    run = build_run_config(composed("scenario=paper_array"))
    assert run.radio.uav_antenna == ArrayAntenna() and run.scenario_params.inputs == "paper"
    prob = run.scenario_params.problems(2, run.radio, run.geometry)
    assert prob.starts.shape == (100, 4, 2) and prob.jammer.shape == (100, 1, 2)
    from uavswarm.problems.inputs import default_test_inputs_path, load_paper_test_inputs

    starts, jam = load_paper_test_inputs(default_test_inputs_path())
    assert torch.equal(prob.starts, starts) and torch.equal(prob.jammer[:, 0], jam)
    assert build_run_config(composed("scenario=paper_array", "antenna=uca6")).radio.uav_antenna == ArrayAntenna(
        "uca", 6
    )


def _lift(p, z):
    return torch.cat([p, torch.full_like(p[..., :1], z)], -1)


@pytest.mark.parametrize(
    "arr, n, j", [(ArrayAntenna(), 4, 1), (ArrayAntenna("uca", 6), 5, 3), (ArrayAntenna("ula", 2, 0.25, 40.0), 3, 2)]
)
def test_the_array_in_3d_is_the_planes_at_one_altitude_and_matches_a_3d_reference(arr, n, j):
    """3-D positions with an array: at one altitude the plane's numbers bit for bit; at random
    altitudes an independent per-sample reference that builds every steering vector from the
    direction vector (its horizontal part over its length) rather than from angles."""
    cfg = RadioConfig.preset("standard", uav_antenna=arr)
    g = torch.Generator().manual_seed(11 * n + j)
    pos = torch.rand(6, n, 2, generator=g, dtype=torch.float64) * 80.0
    jam = torch.rand(6, j, 2, generator=g, dtype=torch.float64) * 900.0 - 450.0
    flat = link_metrics(pos, "strongest", jam, cfg, multi_jammer=True)
    high = link_metrics(_lift(pos, 60.0), "strongest", _lift(jam, 60.0), cfg, multi_jammer=True)
    assert torch.equal(flat.fitness, high.fitness) and torch.equal(flat.capacity, high.capacity)
    pos3 = torch.cat([pos, 30.0 + 90.0 * torch.rand(6, n, 1, generator=g, dtype=torch.float64)], -1)
    jam3 = torch.cat([jam, 200.0 * torch.rand(6, j, 1, generator=g, dtype=torch.float64)], -1)
    m = link_metrics(pos3, "strongest", jam3, cfg, multi_jammer=True)
    assert not torch.allclose(m.fitness, flat.fitness)
    for b in range(6):
        cap, used, c_avg, c_min, fit = reference.array_link_metrics(pos3[b].tolist(), jam3[b].tolist(), cfg)
        assert m.c_avg[b].item() == pytest.approx(c_avg, rel=1e-8)
        assert m.c_min[b].item() == pytest.approx(c_min, rel=1e-8)
        assert m.used[b].tolist() == used
        assert torch.allclose(m.capacity[b], torch.tensor(cap, dtype=torch.float64), rtol=1e-8)


def test_an_elevated_direction_is_the_closed_form_array_factor_of_its_horizontal_part():
    """A horizontal ULA steered to (phi0, el0): toward (phi, el) |AF|^2 is the closed form with
    psi = 2 pi d (cos el cos phi - cos el0 cos phi0); a partner straight above (cos el = 0) gets
    |sum of the weights|^2 / |w|^2, and el and -el look alike."""
    m, d = 6, 0.5
    arr = ArrayAntenna("ula", m, d, floor_db=-200.0)
    phi0, el0 = 25.0, 40.0
    w = arr.steering(torch.tensor(phi0, dtype=torch.float64), torch.tensor(el0, dtype=torch.float64))
    phis = torch.linspace(-180.0, 180.0, 181, dtype=torch.float64)
    for el in (0.0, 30.0, -65.0):
        got = arr.weight_gain_db(w, phis, torch.full_like(phis, el))
        want = []
        for p in phis.tolist():
            psi = (
                2
                * math.pi
                * d
                * (
                    math.cos(math.radians(el)) * math.cos(math.radians(p))
                    - math.cos(math.radians(el0)) * math.cos(math.radians(phi0))
                )
            )
            af2 = float(m * m) if abs(math.sin(psi / 2)) < 1e-12 else (math.sin(m * psi / 2) / math.sin(psi / 2)) ** 2
            want.append(10 * math.log10(max(af2 / m, 1e-30)))
        want = torch.tensor(want, dtype=torch.float64)
        keep = want > -60.0
        assert torch.allclose(got[keep], want[keep], atol=1e-9)
    up = arr.weight_gain_db(w, torch.tensor(0.0, dtype=torch.float64), torch.tensor(90.0, dtype=torch.float64))
    assert float(up) == pytest.approx(10 * math.log10(abs(complex(w.sum())) ** 2 / m), abs=1e-9)
    a, b = (arr.weight_gain_db(w, phis, torch.full_like(phis, e)) for e in (35.0, -35.0))
    assert torch.equal(a, b)
