"""The main job: `python evaluate.py`. Every algorithm (ga, knn, rf, xgb, ppo, random) on the
continuous test set under rules 1, 2 and 3; tables, samples and figures in `out_dir`
(default results/). Missing trained artefacts are made first (small ones), and it says so.
"""

import sys

import hydra
from omegaconf import DictConfig, OmegaConf

from uavswarm.config import ConfigError, build_run_config
from uavswarm.workflows import evaluate


@hydra.main(config_path="conf", config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    try:
        run = build_run_config(OmegaConf.to_container(cfg, resolve=True))
    except ConfigError as exc:
        print(f"configuration error: {exc}", file=sys.stderr)
        sys.exit(2)
    evaluate(run)


if __name__ == "__main__":
    main()
