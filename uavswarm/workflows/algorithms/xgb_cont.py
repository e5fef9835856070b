"""algo=xgb_cont: algo=xgb's learner fitted on drawn scenes of the paper's world planned by the
teacher (CMA-ES under teacher=auto), beside the paper's discrete data set
(``uavswarm.workflows.learners.make_drawn``)."""

from dataclasses import dataclass

from uavswarm.workflows.algorithms import xgb
from uavswarm.workflows.learners import DrawnFields, make_drawn


@dataclass(frozen=True)
class Params(xgb.Params, DrawnFields):
    def __post_init__(self) -> None:
        xgb.Params.__post_init__(self)
        self.check_drawn()


train, plan = make_drawn("xgb", "xgb_cont")
