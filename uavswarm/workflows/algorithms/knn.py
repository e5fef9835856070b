"""algo=knn: distance-weighted k-nearest neighbours on standardised features (scikit-learn)."""

from dataclasses import dataclass

from uavswarm.learning.sl import SLConfig
from uavswarm.workflows.learners import make_plan, make_plan_problem, make_train


@dataclass(frozen=True)
class Params:
    k: int = SLConfig.k  # the paper's best k for rule 1; sweep with `-m algo.k=1,2,3,5,8,15`

    def __post_init__(self) -> None:
        SLConfig(learner="knn", k=self.k)  # validates


train, plan, plan_problem = make_train("knn"), make_plan("knn"), make_plan_problem("knn")
