"""algo=cmaes: batched CMA-ES (uavswarm.cmaes), warm-started by a short GA at the same total
budget by default, optionally polished by gradient ascent: the ``cmaes`` row of evaluate.py and
a teacher for the data sets (``algo.task=dataset``)."""

from __future__ import annotations

from dataclasses import dataclass

from ..._checks import require_ints
from ...cmaes import CMAESConfig
from ...ga import GAConfig
from ...gradient import GradientConfig
from ...optimize import HybridConfig
from .. import planners
from ..planners import TaskFields


@dataclass(frozen=True)
class Params(CMAESConfig, TaskFields):
    """CMA-ES's settings (``CMAESConfig``; ``budget`` is the whole run's, warm start included),
    the GA warm start and the polish switch. The defaults are the best measured at the GA's
    budget of 2,500 evaluations per scene (benchmarks/planners.py): 25 GA generations (1,300
    evaluations), then CMA-ES from the GA's best with a small step (sigma0 = 0.05 of the cell)."""

    budget: int = 2550
    sigma0: float = 0.05
    restarts: str = "none"
    #: generations of the paper's GA (population 50) before CMA-ES, which starts from its best; 0: none
    ga_generations: int = 25
    polish: bool = False
    polish_steps: int = 50

    def __post_init__(self) -> None:
        CMAESConfig.__post_init__(self)
        self.check_task()
        require_ints(self, ("ga_generations",), 0)
        GradientConfig(starts=0, steps=self.polish_steps)  # validates
        if self.budget <= self._ga_budget():
            raise ValueError(f"budget={self.budget} leaves nothing for CMA-ES after {self.ga_generations} GA "
                             f"generations ({self._ga_budget()} evaluations)")

    def _ga_budget(self) -> int:
        return 0 if self.ga_generations == 0 else GAConfig().population * (self.ga_generations + 1)

    def cmaes_config(self) -> CMAESConfig:
        return CMAESConfig(budget=self.budget - self._ga_budget(), population=self.population, sigma0=self.sigma0,
                           restarts=self.restarts, tol_sigma=self.tol_sigma, stall_generations=self.stall_generations)

    def planner_config(self):
        stages = ((GAConfig(generations=self.ga_generations),) if self.ga_generations else ()) + (self.cmaes_config(),)
        polish = GradientConfig(starts=0, steps=self.polish_steps) if self.polish else None
        if len(stages) == 1 and polish is None:
            return stages[0]
        return HybridConfig(stages=stages, polish=polish)


train = planners.train
plan = planners.make_plan("cmaes")
