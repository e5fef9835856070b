"""algo=xgb: XGBoost, multi-output, tree_method="hist" (on CUDA with device=cuda)."""

from dataclasses import dataclass

from uavswarm.learning.sl import SLConfig
from uavswarm.workflows.learners import make_plan, make_plan_problem, make_train


@dataclass(frozen=True)
class Params:
    xgb_trees: int = SLConfig.xgb_trees
    xgb_max_depth: int = SLConfig.xgb_max_depth
    xgb_learning_rate: float = SLConfig.xgb_learning_rate

    def __post_init__(self) -> None:
        SLConfig(
            learner="xgb",
            xgb_trees=self.xgb_trees,
            xgb_max_depth=self.xgb_max_depth,
            xgb_learning_rate=self.xgb_learning_rate,
        )  # validates


train, plan, plan_problem = make_train("xgb"), make_plan("xgb"), make_plan_problem("xgb")
