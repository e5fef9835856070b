"""Jammer power schedules (uavswarm.physics.jammers.POWERS): their offsets in closed form, the kernel's
jammer_power_db against a RadioConfig with that power, the scorer's reactive schedule against a
timeslot-by-timeslot hand computation, and the environment that sees only the received power."""

from __future__ import annotations

import dataclasses

import pytest
import torch

from uavswarm.learning.env import EnvConfig, SwarmEnvCore
from uavswarm.physics.jammers import POWERS, power_from_dict
from uavswarm.physics.radio import RadioConfig, link_metrics, nulls_at_strongest
from uavswarm.problems.epoch import EpochProblem, flown_powers, score_finals
from uavswarm.problems.worlds import WorldConfig


def test_the_schedules_offsets_in_closed_form():
    assert set(POWERS) == {"constant", "ramp", "duty", "reactive"}
    ramp = power_from_dict({"model": "ramp", "rate_db_per_s": 2.0, "start_s": 4.0, "max_db": 10.0})
    got = ramp.offsets(1, 2, 6, 2.23)[0, :, 0]
    want = [min(10.0, max(0.0, 2.0 * (t * 2.23 - 4.0))) for t in range(6)]
    assert got.tolist() == pytest.approx(want, abs=1e-5)
    duty = power_from_dict(
        {"model": "duty", "period_s": 4.0, "on_fraction": 0.5, "off_db": -40.0, "random_phase": False}
    )
    assert duty.offsets(1, 1, 6, 1.0)[0, :, 0].tolist() == [0.0, 0.0, -40.0, -40.0, 0.0, 0.0]
    g = torch.Generator().manual_seed(0)
    drawn = power_from_dict({"model": "duty", "period_s": 4.46}).offsets(500, 1, 6, 2.23, generator=g)
    assert set(drawn.unique().tolist()) == {0.0, -40.0} and 0.4 < float((drawn == 0).float().mean()) < 0.6
    react = power_from_dict({"model": "reactive", "threshold_bps": 1e6, "step_db": 3.0, "decay_db": 1.0, "max_db": 4.0})
    off = torch.tensor([[0.0], [3.0], [0.5]])
    assert react.react(off, torch.tensor([2e6, 2e6, 10.0])).tolist() == [[3.0], [4.0], [0.0]]
    with pytest.raises(ValueError, match="drawn at random: pass generator"):
        power_from_dict({"model": "duty"}).offsets(1, 1, 6, 2.23)
    with pytest.raises(ValueError, match="unknown jammer power schedule 'pulse'"):
        power_from_dict({"model": "pulse"})
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['rate'\]"):
        power_from_dict({"model": "ramp", "rate": 1.0})
    with pytest.raises(ValueError, match="off_db"):
        power_from_dict({"model": "duty", "off_db": 3.0})


def test_a_power_offset_is_a_louder_jammer_in_the_kernel():
    pos = torch.rand(64, 5, 2, generator=torch.Generator().manual_seed(1), dtype=torch.float64) * 60
    jam = torch.tensor([[60.0, 500.0], [30.0, -400.0]], dtype=torch.float64)
    louder = dataclasses.replace(RadioConfig.preset("standard"), jammer_power_dbm=110.0)
    a = link_metrics(
        pos,
        "strongest",
        jam[:1],
        RadioConfig.preset("standard"),
        multi_jammer=True,
        jammer_power_db=torch.tensor([10.0]),
    )
    b = link_metrics(pos, "strongest", jam[:1], louder, multi_jammer=True)
    torch.testing.assert_close(a.fitness, b.fitness, rtol=1e-12, atol=0)
    # the second jammer silenced by -300 dB: the first one's metrics alone
    two = link_metrics(pos, "strongest", jam, multi_jammer=True, jammer_power_db=torch.tensor([0.0, -300.0]))
    one = link_metrics(pos, "strongest", jam[:1], multi_jammer=True)
    torch.testing.assert_close(two.fitness, one.fitness, rtol=1e-9, atol=0)
    # which jammer is the strongest follows the power: the south one made 60 dB louder
    north = nulls_at_strongest(pos, jam, jammer_power_db=torch.tensor([0.0, -300.0]))
    south = nulls_at_strongest(pos, jam, jammer_power_db=torch.tensor([0.0, 60.0]))
    assert (north > 0).all() and (south < 0).all()  # the null's bearing points north, then south


def test_a_reactive_schedule_is_scored_timeslot_by_timeslot():
    """Threshold 0 bit/s, +10 dB a step, at most +10: timeslot 0 at 0 dB, every later one at +10 dB,
    so the plan's mean F is (F_0 + F_1..5 at +10 dB) / 6."""
    g = torch.Generator().manual_seed(2)
    starts = torch.rand(6, 4, 2, generator=g, dtype=torch.float64) * 60
    jam = torch.tensor([[60.0, 500.0]], dtype=torch.float64).expand(6, 1, 2).clone()
    finals = starts + torch.tensor([60.0, 0.0], dtype=torch.float64)
    react = power_from_dict({"model": "reactive", "threshold_bps": 0.0, "step_db": 10.0, "max_db": 10.0})
    prob = EpochProblem(starts, jam, 1, jammer_power=react)
    got = score_finals(prob, finals).fitness
    traj = torch.stack([starts + t / 5 * (finals - starts) for t in range(6)], 1)
    f0 = link_metrics(traj[:, 0], "strongest", jam, multi_jammer=True).fitness
    f10 = link_metrics(
        traj[:, 1:], "strongest", jam.unsqueeze(1), multi_jammer=True, jammer_power_db=torch.tensor([10.0])
    ).fitness
    torch.testing.assert_close(got, (f0 + f10.sum(-1)) / 6, rtol=1e-10, atol=0)
    assert flown_powers(prob, traj)[:, :, 0].tolist() == [[0.0] + [10.0] * 5] * 6
    # a schedule at 0 dB all along is the paper's jammer; a random one needs its draw
    assert EpochProblem(starts, jam, 1, jammer_power=power_from_dict({"model": "constant"})).jammer_power is None
    with pytest.raises(ValueError, match="pass power_path"):
        EpochProblem(starts, jam, 1, jammer_power=power_from_dict({"model": "duty"}))


def test_the_environment_sees_the_power_only_as_received():
    """A world with a duty cycle, in the closed loop: the jammer's power follows the drawn schedule
    step by step, each step's reward is the kernel's F at that power, and the observation carries
    each UAV's received jammer power (and never the schedule)."""
    world = WorldConfig(n_uavs=4, jammers=[[0.0, 120.0, 400.0, 400.0]], power={"model": "duty", "period_s": 4.46})
    plain = SwarmEnvCore(
        EnvConfig(num_envs=8, mode="timeslot", rule=1, world=dataclasses.replace(world, power={"model": "constant"}))
    )
    core = SwarmEnvCore(EnvConfig(num_envs=8, mode="timeslot", rule=1, world=world))
    assert core.obs_dims["policy"] == plain.obs_dims["policy"] + 4 and core.power_path.shape == (8, 6, 1)
    assert set(core.power_path.unique().tolist()) <= {0.0, -40.0}
    forward = torch.zeros(8, core.num_actions)
    forward[:, 0::2] = 12.0 / 44.6
    for k in range(5):
        reward, *_ = core.step(forward)
        assert torch.equal(core.power, core.power_path[:, k + 1])
        m = link_metrics(core.pos, "strongest", core.jammer, core.radio, multi_jammer=True, jammer_power_db=core.power)
        torch.testing.assert_close(reward, torch.log10(1 + m.fitness), rtol=1e-5, atol=1e-6)
        obs = core.observations()["policy"]
        torch.testing.assert_close(obs[:, -5:-1], m.interference_dbm / 100.0, rtol=1e-5, atol=1e-6)


def test_a_reactive_jammer_raises_its_power_when_the_links_recover():
    world = WorldConfig(
        n_uavs=4,
        jammers=[[0.0, 120.0, 400.0, 400.0]],
        power={"model": "reactive", "threshold_bps": 0.0, "step_db": 3.0, "max_db": 6.0},
    )
    core = SwarmEnvCore(EnvConfig(num_envs=3, mode="agents", rule=1, world=world))
    assert core.power_path is None and core.power.eq(0).all()
    for want in (3.0, 6.0, 6.0):
        core.step(torch.zeros(3, 4, 2))
        assert core.power.eq(want).all()
    core.reset()
    assert core.power.eq(0).all()
    assert "power" in world.to_dict() and "power" not in WorldConfig().to_dict()
