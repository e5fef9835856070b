"""The main job: `python evaluate.py`. Every algorithm (ga, knn, rf, xgb, ppo, random) on the
continuous test set under rules 1, 2 and 3; tables, samples and figures in `out_dir`
(default results/). Missing trained artefacts are made first (small ones), and it says so.
"""

import hydra
from omegaconf import DictConfig

from uavswarm.config import from_hydra
from uavswarm.workflows import evaluate


@hydra.main(config_path="conf", config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    evaluate(from_hydra(cfg))


if __name__ == "__main__":
    main()
