"""The main job: `python evaluate.py`. Every algorithm (ga, cmaes, knn, rf, xgb, ppo, random) on the
continuous test set under rules 1, 2 and 3; tables, samples and figures in `out_dir`
(default results/). Trained artefacts are found by the fingerprint of this configuration, in
artifacts_dir or shipped in assets/; what is missing is made first (the full GA data sets and
learners; a small stand-in PPO policy for a configuration without one), and it says so.
`eval.quick=true` is the smoke run (learners on the shipped small data sets).
"""

import hydra
from omegaconf import DictConfig

from uavswarm.workflows import evaluate
from uavswarm.workflows.config import from_hydra, register_configs

register_configs()  # algo=<name> and scenario=<name> come from the registry's dataclasses


@hydra.main(config_path="conf", config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    evaluate(from_hydra(cfg, "evaluate"))


if __name__ == "__main__":
    main()
