"""algo=knn_cont: algo=knn's learner fitted on drawn scenes of the paper's world planned by the
teacher (CMA-ES under teacher=auto), beside the paper's discrete data set
(``uavswarm.workflows.learners.make_drawn``). Its k is chosen per collision rule by 5-fold
cross-validation on the drawn training scenes (``python scripts/knn_cv.py``: the share of the
teacher's mean F that the decoded plans reach, +meet under rules 1-2, +repair under rule 3),
unless ``k`` (every rule) or ``by_rule`` (the rules it names) set it."""

import dataclasses
from dataclasses import dataclass

from uavswarm._checks import check_by_rule
from uavswarm.learning.sl import SLConfig
from uavswarm.workflows.algorithms import knn
from uavswarm.workflows.learners import DrawnFields, make_drawn

#: each rule's k by 5-fold cross-validation on the drawn training scenes (``scripts/knn_cv.py``)
K_CROSS_VALIDATED = {1: 8, 2: 5, 3: 1}


@dataclass(frozen=True)
class Params(knn.Params, DrawnFields):
    #: the neighbours of every rule; None: each rule's cross-validated k (``K_CROSS_VALIDATED``)
    k: int | None = None
    #: per collision rule, a k that differs from ``k`` ("rule1" .. "rule3" -> {"k": value})
    by_rule: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.k is not None:
            knn.Params.__post_init__(self)
        object.__setattr__(self, "by_rule", check_by_rule(self.by_rule, ("k",), "by_rule"))
        for rule, values in self.by_rule.items():
            try:
                SLConfig(learner="knn", k=values["k"])
            except ValueError as exc:
                raise ValueError(f"by_rule.{rule}.k: {exc}") from None
        self.check_drawn()

    def k_for(self, rule: int) -> int:
        """Rule ``rule``'s k: ``by_rule``'s, else ``k``, else the cross-validated one."""
        named = self.by_rule.get(f"rule{rule}", {})
        return named.get("k", K_CROSS_VALIDATED[rule] if self.k is None else self.k)


train, plan = make_drawn("knn", "knn_cont")
