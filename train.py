"""Train (or run) one algorithm: `python train.py algo=ppo rule=2`.

algo=ga runs the chosen scenario (scenario=progressing|mission|adaptive|static_antenna|
static_formation) or, with algo.task=dataset, builds the GA data set; algo=knn|rf|xgb fits a
learner; algo=ppo trains PPO; algo=random|null_to_jammer scores the baseline. Artefacts go to
the Hydra run directory and to `artifacts_dir`, where evaluate.py finds them.
"""

import sys

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from uavswarm.config import ConfigError, build_run_config
from uavswarm.workflows import train


@hydra.main(config_path="conf", config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> dict:
    try:
        run = build_run_config(OmegaConf.to_container(cfg, resolve=True))
    except ConfigError as exc:
        print(f"configuration error: {exc}", file=sys.stderr)
        sys.exit(2)
    return train(run, HydraConfig.get().runtime.output_dir)


if __name__ == "__main__":
    main()
