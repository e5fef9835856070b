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
