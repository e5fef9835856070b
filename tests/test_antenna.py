import math

import pytest
import torch

from uavswarm.physics.antenna import (
    JAMMER_TABLE,
    NullSteeringPattern,
    OmniPattern,
    TablePattern,
    TwoElementNullPattern,
    pattern_from_name,
    wrapped_angle_deg,
)


def test_null_steering_values():
    g = NullSteeringPattern().gain_db(torch.tensor([0.0, 20.0, 40.0, 90.0, 180.0], dtype=torch.float64))
    expected = [-30.0, -22.5, -15.0, -15 + 25 * math.tanh(1.0), -15 + 25 * math.tanh(2.8)]
    assert g.tolist() == pytest.approx(expected, abs=1e-12)
    assert g[-1].item() == pytest.approx(9.8, abs=0.05)  # MODEL.md: about +9.8 dB at 180 degrees


def test_null_steering_continuous_and_monotone():
    d = torch.linspace(0, 180, 3601, dtype=torch.float64)
    g = NullSteeringPattern().gain_db(d)
    assert torch.all(g[1:] > g[:-1])
    left = NullSteeringPattern().gain_db(torch.tensor([40.0 - 1e-9], dtype=torch.float64))
    assert left.item() == pytest.approx(-15.0, abs=1e-6)


def test_jammer_table_interpolates_linearly():
    pat = TablePattern()
    angles = torch.tensor([a for a, _ in JAMMER_TABLE], dtype=torch.float64)
    assert pat.gain_db(angles).tolist() == pytest.approx([g for _, g in JAMMER_TABLE], abs=1e-12)
    mids = torch.tensor([22.5, 67.5, 142.5, 165.0], dtype=torch.float64)
    expected = [(10 + 5.94) / 2, (5.94 - 22.5) / 2, (-10.315 - 14.38) / 2, (-14.38 - 7.0) / 2]
    assert pat.gain_db(mids).tolist() == pytest.approx(expected, abs=1e-12)


def test_wrapped_angle_mirrors_about_180():
    a = torch.tensor([10.0, 350.0, -10.0, 190.0, 540.0, -170.0], dtype=torch.float64)
    assert wrapped_angle_deg(a, torch.zeros_like(a)).tolist() == pytest.approx([10, 10, 10, 170, 180, 170])


def test_omni_and_two_element():
    assert OmniPattern().gain_db(torch.rand(5)).tolist() == [0.0] * 5
    pat = TwoElementNullPattern()
    g = pat.gain_db(torch.tensor([0.0, 180.0], dtype=torch.float64))
    assert g[0].item() == pat.floor_db  # a true null, floored
    # lambda/4 endfire pair: directivity 2 -> +3.01 dBi at the main lobe (180 degrees off the null)
    assert g[1].item() == pytest.approx(10 * math.log10(2.0), abs=1e-9)
    # the directivity is the sphere average of the pattern: integrate numerically
    d = torch.linspace(0, math.pi, 200001, dtype=torch.float64)
    lin = 10 ** (pat.gain_db(torch.rad2deg(d)).clamp_min(-300) / 10)
    mean = torch.trapezoid(lin * torch.sin(d), d) / 2
    assert mean.item() == pytest.approx(1.0, abs=1e-4)


def test_bad_patterns():
    with pytest.raises(ValueError, match="unknown antenna pattern 'dish'"):
        pattern_from_name("dish")
    with pytest.raises(ValueError, match="strictly increasing"):
        TablePattern(((0.0, 1.0), (90.0, 0.0), (90.0, 2.0), (180.0, 0.0)))
    with pytest.raises(ValueError, match="knee_deg"):
        NullSteeringPattern(knee_deg=200.0)


# -- the boundaries and the closed forms, one test per kind of bug ----------------------------------
def test_null_steering_under_autograd_is_the_same_curve():
    """gain_db has an out-of-place branch for autograd: the same values, and the tanh slope of
    the closed form (d/dD of amplitude tanh((D - knee) / scale) at the knee = amplitude / scale)."""
    p = NullSteeringPattern()
    d = torch.tensor([0.0, 10.0, 39.0, 40.0, 41.0, 75.0, 120.0, 180.0], dtype=torch.float64)
    plain = p.gain_db(d.clone())
    x = d.clone().requires_grad_(True)
    g = p.gain_db(x)
    assert g.detach().tolist() == pytest.approx(plain.tolist(), abs=1e-12)
    g.sum().backward()
    slope_below = (p.knee_db - p.null_db) / p.knee_deg  # 0.375 dB/degree
    above = [
        p.tanh_amplitude_db / p.tanh_scale_deg * (1 - math.tanh((v - p.knee_deg) / p.tanh_scale_deg) ** 2)
        for v in (41.0, 75.0, 120.0, 180.0)
    ]
    assert x.grad[:3].tolist() == pytest.approx([slope_below] * 3, abs=1e-12)
    assert x.grad[4:].tolist() == pytest.approx(above, rel=1e-9)


def test_pattern_boundaries_are_where_the_messages_say():
    NullSteeringPattern(tanh_scale_deg=0.5)  # any positive scale
    with pytest.raises(ValueError, match=r"tanh_scale_deg must be > 0, got 0.0"):
        NullSteeringPattern(tanh_scale_deg=0.0)
    TwoElementNullPattern(spacing_wavelengths=0.5)  # the closed upper end
    with pytest.raises(
        ValueError, match=r"^TwoElementNullPattern.spacing_wavelengths must lie in \(0, 0.5\], got 0.51$"
    ):
        TwoElementNullPattern(spacing_wavelengths=0.51)
    for table in (((0.0, 0.0), (170.0, 1.0)), ((10.0, 0.0), (180.0, 1.0))):  # either end wrong
        with pytest.raises(ValueError, match="TablePattern angles must run from 0 to 180 degrees"):
            TablePattern(table)


@pytest.mark.parametrize("s", [0.05, 0.1, 0.2, 0.25, 0.3, 0.4, 0.5])
def test_two_element_directivity_and_gain_against_a_numerical_sphere_mean(s):
    """|AF(D)|^2 = 4 sin^2(pi s (1 - cos D)): its peak over D and its mean over the sphere
    (u = cos D uniform), integrated here numerically, give the directivity and the gain."""
    import numpy as np

    u = np.linspace(-1.0, 1.0, 400_001)
    af2 = 4.0 * np.sin(np.pi * s * (1.0 - u)) ** 2
    peak, mean = af2.max(), np.trapezoid(af2, u) / 2.0
    p = TwoElementNullPattern(spacing_wavelengths=s, floor_db=-200.0)
    assert p.directivity() == pytest.approx(peak / mean, rel=1e-6)
    d = torch.tensor([30.0, 90.0, 150.0, 180.0], dtype=torch.float64)
    af = 4.0 * np.sin(np.pi * s * (1.0 - np.cos(np.radians(d.numpy())))) ** 2
    with np.errstate(divide="ignore"):
        want = np.maximum(10 * np.log10(af / mean), -200.0)  # the floor where the array factor vanishes
    assert p.gain_db(d).tolist() == pytest.approx(want.tolist(), abs=1e-5)


def test_array_antenna_boundaries_and_element_positions():
    from uavswarm.physics.antenna import ArrayAntenna

    ArrayAntenna(elements=2)
    ArrayAntenna(floor_db=0.0)
    for bad, match in (
        ({"elements": True}, r"elements must be an int in \[2, 64\], got True"),
        ({"elements": 1}, r"elements must be an int in \[2, 64\], got 1"),
        ({"floor_db": 0.5}, r"floor_db must lie in \[-200, 0\] dB, got 0.5"),
    ):
        with pytest.raises(ValueError, match=match):
            ArrayAntenna(**bad)
    # a ULA: centred on the UAV, spacing apart along its axis
    for m in (2, 3, 5):
        pos = ArrayAntenna(layout="ula", elements=m, spacing_wavelengths=0.5, orientation_deg=90.0).positions()
        ys = [y for _, y in pos]
        assert sum(ys) == pytest.approx(0.0, abs=1e-12)
        assert ys == pytest.approx([(k - (m - 1) / 2) * 0.5 for k in range(m)], abs=1e-12)
        assert [x for x, _ in pos] == pytest.approx([0.0] * m, abs=1e-12)
    with pytest.raises(TypeError, match=r"^an ArrayAntenna has no fixed pattern: .* use ArrayAntenna.weight_gain_db$"):
        ArrayAntenna().gain_db(torch.zeros(1))
