"""algo=rf: a Random Forest (scikit-learn, multi-output), depth-limited."""

from dataclasses import dataclass

from uavswarm.learning.sl import SLConfig
from uavswarm.workflows.learners import make_plan, make_plan_problem, make_train


@dataclass(frozen=True)
class Params:
    rf_trees: int = SLConfig.rf_trees
    rf_max_depth: int | None = SLConfig.rf_max_depth
    rf_min_samples_leaf: int = SLConfig.rf_min_samples_leaf

    def __post_init__(self) -> None:
        SLConfig(
            learner="rf",
            rf_trees=self.rf_trees,
            rf_max_depth=self.rf_max_depth,
            rf_min_samples_leaf=self.rf_min_samples_leaf,
        )  # validates


train, plan, plan_problem = make_train("rf"), make_plan("rf"), make_plan_problem("rf")
