"""Train (or run) one algorithm: `python train.py algo=ppo rule=2`.

algo=ga runs the chosen scenario (scenario=progressing|mission|adaptive|static_antenna|
static_formation) or, with algo.task=dataset, builds the GA data set; algo=knn|rf|xgb fits a
learner; algo=ppo trains PPO; algo=random|null_to_jammer scores the baseline. Artefacts go to
the Hydra run directory and to `artifacts_dir`, where evaluate.py finds them.
"""

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from uavswarm.workflows import train
from uavswarm.workflows.config import from_hydra, register_configs

register_configs()  # algo=<name> and scenario=<name> come from the registry's dataclasses


@hydra.main(config_path="conf", config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> dict:
    return train(from_hydra(cfg, "train"), HydraConfig.get().runtime.output_dir)


if __name__ == "__main__":
    main()
