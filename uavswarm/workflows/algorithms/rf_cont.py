"""algo=rf_cont: algo=rf's learner fitted on drawn scenes of the paper's world planned by the
teacher (CMA-ES under teacher=auto), beside the paper's discrete data set
(``uavswarm.workflows.learners.make_drawn``)."""

from dataclasses import dataclass

from uavswarm.workflows.algorithms import rf
from uavswarm.workflows.learners import DrawnFields, make_drawn


@dataclass(frozen=True)
class Params(rf.Params, DrawnFields):
    def __post_init__(self) -> None:
        rf.Params.__post_init__(self)
        self.check_drawn()


train, plan = make_drawn("rf", "rf_cont")
