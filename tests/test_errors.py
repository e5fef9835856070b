import math

import pytest
import torch

from uavswarm import RadioConfig, epoch_fitness, link_metrics
from uavswarm.physics.geometry import check_collisions, check_rule

POS = torch.rand(5, 4, 2) * 60
NUL = torch.zeros(5, 4)
JAM = torch.tensor([60.0, 500.0])


@pytest.mark.parametrize(
    "pos, nul, jam, match",
    [
        (torch.zeros(5, 4, 4), NUL, JAM, r"positions must have shape \[..., N, 2\].*\(5, 4, 4\)"),
        (torch.zeros(5, 4, 3), NUL, JAM, r"jammer must have shape \[..., 3\] \(as the positions"),
        (torch.zeros(2), NUL, JAM, r"positions must have shape"),
        (torch.zeros(5, 1, 2), torch.zeros(5, 1), JAM, r"at least 2 UAVs.*N = 1"),
        (POS, torch.zeros(5, 3), JAM, r"nulls_deg must have shape \[..., N\] with N = 4.*\(5, 3\)"),
        (POS, NUL, torch.zeros(3), r"jammer must have shape \[..., 2\].*\(3,\)"),
        (POS, NUL, torch.zeros(3, 2), r"do not broadcast: positions \(5,\), nulls_deg \(5,\), jammer \(3,\)"),
    ],
)
def test_wrong_shapes_name_the_argument(pos, nul, jam, match):
    with pytest.raises(ValueError, match=match):
        link_metrics(pos, nul, jam)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("which", ["positions", "nulls_deg", "jammer"])
def test_non_finite_inputs_are_rejected(bad, which):
    args = {"positions": POS.clone(), "nulls_deg": NUL.clone(), "jammer": JAM.clone()}
    args[which].view(-1)[1] = bad
    with pytest.raises(ValueError, match=f"{which} contains NaN or infinite values"):
        link_metrics(args["positions"], args["nulls_deg"], args["jammer"])


def test_unknown_names():
    with pytest.raises(ValueError, match=r"unknown radio preset 'paper'; expected one of \['standard', 'released'\]"):
        RadioConfig.preset("paper")
    with pytest.raises(ValueError, match=r"unknown links mode 'some'; expected one of \['routed', 'all'\]"):
        link_metrics(POS, NUL, JAM, links="some")
    with pytest.raises(ValueError, match="nulls must be a tensor of degrees or 'jammer'"):
        epoch_fitness(torch.zeros(6, 4, 2), "sun", JAM)
    with pytest.raises(ValueError, match="ambiguous with several jammers"):
        epoch_fitness(torch.zeros(6, 4, 2), "jammer", torch.zeros(2, 2), multi_jammer=True)


@pytest.mark.parametrize("rule", [0, 4, "2", 2.0, True, None])
def test_bad_rules(rule):
    with pytest.raises(ValueError, match="collision rule must be 1, 2 or 3, got"):
        check_rule(rule)
    with pytest.raises(ValueError, match="collision rule must be 1, 2 or 3"):
        check_collisions(torch.zeros(6, 4, 2), rule)


def test_bad_config_values():
    with pytest.raises(ValueError, match="RadioConfig.bandwidth_hz must be a finite number > 0, got -1"):
        RadioConfig(bandwidth_hz=-1)
    with pytest.raises(ValueError, match="interference_at must be 'receiver' or 'transmitter', got 'both'"):
        RadioConfig(interference_at="both")
    with pytest.raises(TypeError, match="uav_antenna must have a gain_db"):
        RadioConfig(uav_antenna="omni")
    with pytest.raises(TypeError, match="cfg must be a RadioConfig"):
        link_metrics(POS, NUL, JAM, {"bandwidth_hz": 1})
    with pytest.raises(ValueError, match="multi_jammer=True, jammer must have shape"):
        link_metrics(POS, NUL, JAM, multi_jammer=True)
    with pytest.raises(ValueError, match="dtype must be torch.float32 or torch.float64"):
        link_metrics(POS, NUL, JAM, dtype=torch.float16)
