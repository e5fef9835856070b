"""Hand-computed link budgets, derived here from MODEL.md's formulas with plain math."""

import math

import pytest
import torch

from uavswarm import RadioConfig, link_metrics
from uavswarm.physics.antenna import OmniPattern

LN10 = math.log(10)


def g_null(delta):  # MODEL.md section 1, the UAV pattern
    return -30 + 15 * delta / 40 if delta <= 40 else -15 + 25 * math.tanh((delta - 40) / 50)


def path_loss(d):  # L_d0 = 30 dB at d0 = 1 m, n = 2.7
    return 30 + 27 * math.log10(max(d, 1.0))


def cap(sinr_db):
    return 20e6 * math.log1p(10 ** (sinr_db / 10)) / math.log(2)  # log2(1 + SINR), exact for tiny SINR


def mw(dbm):
    return 10 ** (dbm / 10)


def dbm(mw_):
    return 10 * math.log10(mw_)


def t64(x):
    return torch.tensor(x, dtype=torch.float64)


# --- 2 UAVs: A = (0, 0), B = (100, 0), jammer J = (0, 500); both nulls at 90 degrees (+y)
A, B, J = (0.0, 0.0), (100.0, 0.0), (0.0, 500.0)


def test_two_uavs_standard():
    cfg = RadioConfig.preset("standard")
    # A -> B lies at 0 deg, B -> A at 180 deg: both 90 deg off the nulls, gain -15 + 25 tanh(1) = 4.0399 dB
    g = -15 + 25 * math.tanh(1.0)
    assert g == pytest.approx(4.0399, abs=1e-4)
    s = 20 + 2 * g - 84.0  # L(100) = 30 + 27 * 2 = 84 dB
    assert s == pytest.approx(-55.9203, abs=1e-4)
    # jammer main lobe toward the centroid (50, 0), atan(50/500) = 5.7106 deg east of straight down;
    # A is straight down (5.7106 deg off the lobe), B atan(100/500) = 11.3099 deg east (5.5993 deg off)
    lobe = math.degrees(math.atan2(50, 500))
    off_a, off_b = lobe, math.degrees(math.atan2(100, 500)) - lobe
    assert (off_a, off_b) == (pytest.approx(5.7106, abs=1e-4), pytest.approx(5.5993, abs=1e-4))
    g_ja, g_jb = (10 + (5.94 - 10) * off / 45 for off in (off_a, off_b))  # first segment of the table
    # A's null points exactly at J (-30 dB); B sees J at atan2(500, -100) = 101.31 deg, 11.31 deg off
    i_a = 100 + g_ja - 30 - path_loss(500.0)
    i_b = 100 + g_jb + g_null(math.degrees(math.atan2(500, -100)) - 90) - path_loss(math.hypot(100, 500))
    assert i_a == pytest.approx(-23.387, abs=1e-3)
    c_ab = cap(s - dbm(mw(i_b) + mw(-100)))  # A -> B: interference at the receiver B
    c_ba = cap(s - dbm(mw(i_a) + mw(-100)))
    m = link_metrics(t64([A, B]), t64([90.0, 90.0]), t64(J), cfg)
    assert m.capacity[0, 1].item() == pytest.approx(c_ab, rel=1e-10)
    assert m.capacity[1, 0].item() == pytest.approx(c_ba, rel=1e-10)
    assert m.capacity[0, 0].item() == 0.0 and m.capacity[1, 1].item() == 0.0
    assert m.interference_dbm.tolist() == pytest.approx([i_a, i_b], abs=1e-9)
    assert m.used.tolist() == [[False, True], [True, False]]
    assert m.c_avg.item() == pytest.approx((c_ab + c_ba) / 2, rel=1e-10)
    assert m.c_min.item() == pytest.approx(min(c_ab, c_ba), rel=1e-10)
    assert m.fitness.item() == pytest.approx((c_ab + c_ba) / 2 * min(c_ab, c_ba), rel=1e-10)


def test_two_uavs_released():
    cfg = RadioConfig.preset("released")

    def rx(p, g_sum, d):  # (a): P + G_tx + G_rx - 21.98 - 20 log10(lambda / d) - L(d)
        return p + g_sum - 21.98 - 20 * math.log10(0.125 / d) - path_loss(d)

    g = -15 + 25 * math.tanh(1.0)
    s = rx(20, 2 * g, 100.0)
    assert s == pytest.approx(-55.9203 - 21.98 + 58.0618, abs=1e-3)  # -20 log10(0.125/100) = +58.06
    # isotropic jammer; (c) each UAV's interference truncated toward zero
    i_a = math.trunc(rx(100, -30, 500.0))
    i_b = math.trunc(rx(100, g_null(math.degrees(math.atan2(500, -100)) - 90), math.hypot(100, 500)))
    assert (i_a, i_b) == (17, 21)
    # (b) link i -> j uses the interference at the transmitter i
    c_ab = cap(s - dbm(mw(i_a) + mw(-100)))
    c_ba = cap(s - dbm(mw(i_b) + mw(-100)))
    m = link_metrics(t64([A, B]), t64([90.0, 90.0]), t64(J), cfg)
    assert m.interference_dbm.tolist() == [17.0, 21.0]
    assert m.capacity[0, 1].item() == pytest.approx(c_ab, rel=1e-10)
    assert m.capacity[1, 0].item() == pytest.approx(c_ba, rel=1e-10)
    assert m.fitness.item() == pytest.approx((c_ab + c_ba) / 2 * min(c_ab, c_ba), rel=1e-10)


# --- 4 UAVs on a 50 m square, jammer at its centre, every null pointing at the centre
SQUARE = [(0.0, 0.0), (50.0, 0.0), (0.0, 50.0), (50.0, 50.0)]
CENTRE = (25.0, 25.0)
NULLS = [45.0, 135.0, -45.0, -135.0]
SIDES = [(0, 1), (0, 2), (1, 3), (2, 3)]
DIAGS = [(0, 3), (1, 2)]


def _square_expectations(rx, interference):
    """Capacities of the square, from the received-power rule rx and per-UAV interference (dBm)."""
    g_side = g_null(45.0)  # a side leaves 45 deg off the null at both ends: -15 + 25 tanh(0.1)
    g_diag = g_null(0.0)  # a diagonal runs straight through the null: -30 dB at both ends
    s_side, s_diag = rx(20, 2 * g_side, 50.0), rx(20, 2 * g_diag, math.hypot(50, 50))
    return s_side, s_diag


def _check_square(m, c, routed_pairs):
    cap_ = m.capacity
    for i in range(4):
        for j in range(4):
            if i != j:
                assert cap_[i, j].item() == pytest.approx(c[i][j], rel=1e-10), (i, j)
    expected_used = [[False] * 4 for _ in range(4)]
    for i, j in routed_pairs:
        expected_used[i][j] = expected_used[j][i] = True
    assert m.used.tolist() == expected_used
    vals = [c[i][j] for i in range(4) for j in range(4) if expected_used[i][j]]
    assert m.c_avg.item() == pytest.approx(sum(vals) / len(vals), rel=1e-10)
    assert m.c_min.item() == pytest.approx(min(vals), rel=1e-10)


def test_four_uavs_released_square():
    cfg = RadioConfig.preset("released")

    def rx(p, g_sum, d):
        return p + g_sum - 21.98 - 20 * math.log10(0.125 / d) - path_loss(d)

    d_j = math.hypot(25, 25)
    i_raw = rx(100, -30, d_j)  # every UAV sees the jammer in its null, at 35.36 m
    assert i_raw == pytest.approx(25.243, abs=1e-3)
    i = math.trunc(i_raw)  # 25 dBm
    s_side, s_diag = _square_expectations(rx, i)
    c_side, c_diag = cap(s_side - dbm(mw(i) + mw(-100))), cap(s_diag - dbm(mw(i) + mw(-100)))
    # 1/c_diag > 2/c_side: a diagonal pair is better served through a corner, so no diagonal is routed
    assert 1 / c_diag > 2 / c_side
    c = [[0.0] * 4 for _ in range(4)]
    for a, b in SIDES:
        c[a][b] = c[b][a] = c_side
    for a, b in DIAGS:
        c[a][b] = c[b][a] = c_diag
    m = link_metrics(t64(SQUARE), t64(NULLS), t64(CENTRE), cfg)
    assert m.interference_dbm.tolist() == [25.0] * 4
    _check_square(m, c, SIDES)
    assert m.fitness.item() == pytest.approx(c_side * c_side, rel=1e-10)
    full = link_metrics(t64(SQUARE), t64(NULLS), t64(CENTRE), cfg, links="all")
    assert full.c_avg.item() == pytest.approx((8 * c_side + 4 * c_diag) / 12, rel=1e-10)
    assert full.c_min.item() == pytest.approx(c_diag, rel=1e-10)


def test_four_uavs_standard_square_directional_jammer():
    cfg = RadioConfig.preset("standard")

    def rx(p, g_sum, d):
        return p + g_sum - path_loss(d)

    # the jammer sits on the centroid: its lobe direction is atan2(0, 0) = 0 deg, so UAVs 1 and 3
    # (bearings -45 and +45 deg) get the 45-deg table gain 5.94 dB, UAVs 0 and 2 (+-135 deg) -10.315 dB
    d_j = math.hypot(25, 25)
    g_tab = [-10.315, 5.94, -10.315, 5.94]
    interf = [100 + g - 30 - path_loss(d_j) for g in g_tab]
    s_side, s_diag = _square_expectations(rx, interf)
    c = [[0.0] * 4 for _ in range(4)]
    for a in range(4):
        for b in range(4):
            if a != b:
                s = s_diag if (a, b) in DIAGS or (b, a) in DIAGS else s_side
                c[a][b] = cap(s - dbm(mw(interf[b]) + mw(-100)))  # at the receiver
    m = link_metrics(t64(SQUARE), t64(NULLS), t64(CENTRE), cfg)
    assert m.interference_dbm.tolist() == pytest.approx(interf, abs=1e-9)
    # diagonals: 1/C_03 vs the two-hop 1/C_01 + 1/C_13 (and the other corner): all sides are cheaper
    assert 1 / c[0][3] > 1 / c[0][1] + 1 / c[1][3]
    _check_square(m, c, SIDES)


def test_square_with_omni_antennas_and_isotropic_jammer():
    """Everything isotropic: the budget is path loss only, and the square's symmetry is exact."""
    cfg = RadioConfig.preset("standard", uav_antenna=OmniPattern(), jammer_antenna=OmniPattern())
    i = 100 - path_loss(math.hypot(25, 25))
    c_side = cap(20 - path_loss(50) - dbm(mw(i) + mw(-100)))
    m = link_metrics(t64(SQUARE), t64([0.0] * 4), t64(CENTRE), cfg)
    assert m.fitness.item() == pytest.approx(c_side**2, rel=1e-10)
    assert m.capacity[0, 1].item() == pytest.approx(c_side, rel=1e-10)


def test_released_preset_takes_the_true_distance_down_to_centimetres():
    """MODEL.md 1(d): ``released`` does not clamp distances at d0; two UAVs 3.3 cm apart get
    the link budget of 0.033 m (standard clamps at 1 m). Hand-computed with the released rule."""
    cfg = RadioConfig.preset("released")
    assert cfg.distance_floor_m == 1e-6 and RadioConfig.preset("standard").floor_m() == 1.0
    d = 0.033
    a, b, jam = (50.0, 0.0), (50.0 + d, 0.0), (0.0, 500.0)

    def rx(p, g_sum, dist):  # (a) with the unclamped distance: 30 + 27 log10(d) may go below 30 dB
        return p + g_sum - 21.98 - 20 * math.log10(0.125 / dist) - (30 + 27 * math.log10(dist))

    # both nulls at +y: the link runs at 0 / 180 deg, 90 deg off the null, gain -15 + 25 tanh(1)
    g = -15 + 25 * math.tanh(1.0)
    s = rx(20, 2 * g, d)
    assert s == pytest.approx(20 + 2 * g - 21.98 + 20 * math.log10(d / 0.125) - 30 - 27 * math.log10(d), abs=1e-12)
    assert s > rx(20, 2 * g, 1.0) + 10  # far stronger than at the 1 m clamp
    i_a = math.trunc(rx(100, g_null(math.degrees(math.atan2(500, -50)) - 90), math.hypot(50, 500)))
    i_b = math.trunc(rx(100, g_null(math.degrees(math.atan2(500, -50 - d)) - 90), math.hypot(50 + d, 500)))
    c_ab = cap(s - dbm(mw(i_a) + mw(-100)))  # (b) interference at the transmitter
    c_ba = cap(s - dbm(mw(i_b) + mw(-100)))
    m = link_metrics(t64([a, b]), t64([90.0, 90.0]), t64(jam), cfg)
    assert m.interference_dbm.tolist() == [float(i_a), float(i_b)]
    assert m.capacity[0, 1].item() == pytest.approx(c_ab, rel=1e-10)
    assert m.capacity[1, 0].item() == pytest.approx(c_ba, rel=1e-10)
    # d = 0 stays finite (the floor), and standard still clamps at d0 = 1 m
    same = link_metrics(t64([a, a]), t64([90.0, 90.0]), t64(jam), cfg)
    assert bool(torch.isfinite(same.fitness)) and same.fitness.item() > m.fitness.item()
    std = link_metrics(t64([a, b]), t64([90.0, 90.0]), t64(jam), RadioConfig.preset("standard"))
    s_clamped = 20 + 2 * g - 30.0  # L(d) = L(d0) = 30 dB for d <= 1 m
    i_rx = std.interference_dbm[1].item()  # standard: interference at the receiver B
    assert std.capacity[0, 1].item() == pytest.approx(cap(s_clamped - dbm(mw(i_rx) + mw(-100))), rel=1e-10)
