"""uavswarm.workflows.envs: a run's environment, and the field's RL libraries as its clients.

:func:`run_env_config` is the one way from a run's configuration (:class:`~uavswarm.workflows.config.RunConfig`)
to the environment's (:class:`~uavswarm.learning.env.EnvConfig`): its radio, geometry, links,
rule-3 check and, in a world, the world and how it observes the jammers. PPO's environments are made
by it, and so are the clients'.

:func:`env_config` is the same from a scenario's name, as on the command line (``scenario=swarm8_patrol
rule=3``: composed by Hydra from ``conf/``, exactly as ``train.py`` composes it), or from a
:class:`~uavswarm.problems.worlds.WorldConfig`, or ``"paper"`` for the paper's world. The safety
layer is on under rules 2-3 unless told otherwise. The clients below take it:

- :func:`parallel_env`: a PettingZoo ``ParallelEnv`` of the per-agent task over one scene at a time;
- :func:`torchrl_env`: a TorchRL ``EnvBase`` of E scenes with the agents nested under ``"agents"``
  (the ``torchrl`` extra);
- :func:`sb3_vec_env`: a stable-baselines3 ``VecEnv`` of the centralised task over the batched core
  (the ``sb3`` extra).
"""

from __future__ import annotations

import dataclasses
import os

from uavswarm.learning.env import EnvConfig

__all__ = ["CONF_DIR", "compose", "run_env_config", "env_config", "parallel_env", "torchrl_env", "sb3_vec_env"]

#: the Hydra configuration the entry points compose (the repository's ``conf/``)
CONF_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "conf")


def compose(*overrides: str):
    """The run configuration of command-line ``overrides`` (``"scenario=swarm8_patrol"``, ``"rule=3"``),
    composed by Hydra from ``conf/`` as ``train.py`` and ``evaluate.py`` compose theirs (inside one of
    them, from the configuration Hydra already holds); a bad key or value raises
    :class:`~uavswarm.workflows.config.ConfigError`, naming it."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

    from uavswarm.workflows.config import build_run_config, register_configs

    if not os.path.isdir(CONF_DIR):
        raise FileNotFoundError(f"the Hydra configuration {CONF_DIR!r} is missing: install uavswarm from its checkout")
    register_configs()
    if GlobalHydra.instance().is_initialized():  # inside train.py or evaluate.py: their conf/, composed again
        cfg = hydra_compose(config_name="config", overrides=list(overrides))
    else:
        with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
            cfg = hydra_compose(config_name="config", overrides=list(overrides))
    return build_run_config(OmegaConf.to_container(cfg, resolve=True))


def world_presets() -> list[str]:
    """The world presets' names (``conf/scenario/*.yaml``: ``scenario=<name>`` on the command line)."""
    folder = os.path.join(CONF_DIR, "scenario")
    return sorted(f[:-5] for f in os.listdir(folder) if f.endswith(".yaml")) if os.path.isdir(folder) else []


def run_env_config(
    run,
    rule: int,
    *,
    mode: str,
    num_envs: int,
    safety_layer: bool,
    seed: int | None = None,
    device: str | None = None,
    reward: str = "timeslot",
) -> EnvConfig:
    """The environment of a run's models and world under ``rule`` (see the module docstring)."""
    kw = {}
    if run.scenario == "world":
        w = run.scenario_params
        kw = dict(world=w, jammer_obs=w.jammer_obs, bearing_noise_deg=w.bearing_noise_deg)
    return EnvConfig(
        num_envs=num_envs,
        mode=mode,
        rule=rule,
        radio=run.radio,
        geometry=run.geometry,
        links=run.links,
        continuous_rule3=run.continuous_rule3,
        device=device or run.device,
        seed=run.seed if seed is None else seed,
        safety_layer=safety_layer,
        reward=reward,
        **kw,
    )


def env_config(scenario="swarm8_patrol", rule: int = 3, *, mode: str = "agents", num_envs: int = 1, **overrides):
    """The environment of a scenario under ``rule``: ``scenario`` a world preset's name, ``"paper"``
    (the paper's world) or a :class:`~uavswarm.problems.worlds.WorldConfig`; ``overrides``: any
    :class:`~uavswarm.learning.env.EnvConfig` keyword (``safety_layer`` defaults to rule > 1,
    ``seed`` to 0). An unknown preset raises ``ValueError`` naming the known ones."""
    from uavswarm.problems.worlds import WorldConfig

    if isinstance(scenario, WorldConfig):
        run, world = compose(f"rule={rule}"), scenario
    elif scenario == "paper":
        run, world = compose(f"rule={rule}"), None
    elif isinstance(scenario, str) and scenario in world_presets():
        run, world = compose(f"scenario={scenario}", f"rule={rule}"), None
    else:
        raise ValueError(
            f"scenario={scenario!r}: expected a world preset ({', '.join(world_presets())}), 'paper' or a WorldConfig"
        )
    overrides.setdefault("safety_layer", run.rule > 1)
    cfg = run_env_config(run, run.rule, mode=mode, num_envs=num_envs, safety_layer=overrides.pop("safety_layer"))
    if world is not None:
        overrides = {
            "world": world,
            "jammer_obs": world.jammer_obs,
            "bearing_noise_deg": world.bearing_noise_deg,
            **overrides,
        }
    try:
        return dataclasses.replace(cfg, **overrides)
    except TypeError:
        known = sorted(f.name for f in dataclasses.fields(EnvConfig))
        bad = sorted(set(overrides) - set(known))
        raise ValueError(f"unknown environment setting(s) {bad}; expected some of {known}") from None


def parallel_env(scenario="swarm8_patrol", rule: int = 3, **overrides):
    """A PettingZoo ``ParallelEnv``: the per-agent task over one scene at a time (agents ``uav_0``, ...;
    ``infos[agent]["position"]``), the safety layer on under rules 2-3."""
    from uavswarm.learning.env.pettingzoo_view import SwarmParallelEnv

    return SwarmParallelEnv(env_config(scenario, rule, mode="agents", num_envs=1, **overrides))


def torchrl_env(scenario="swarm8_patrol", rule: int = 2, num_envs: int = 64, **overrides):
    """A TorchRL ``EnvBase`` of ``num_envs`` scenes of the per-agent task (``batch_size=[E]``; the
    agents' keys under ``"agents"``, the team's ``done`` at the root). Needs ``pip install uavswarm[torchrl]``."""
    from uavswarm.learning.env.torchrl_view import SwarmTorchRLEnv

    return SwarmTorchRLEnv(env_config(scenario, rule, mode="agents", num_envs=num_envs, **overrides))


def sb3_vec_env(num_envs: int = 64, scenario="paper", rule: int = 2, mode: str = "epoch", **overrides):
    """A stable-baselines3 ``VecEnv`` of ``num_envs`` swarms of the centralised task (``mode``: "epoch",
    the paper's decision, or "timeslot", the closed loop) over the batched core. Needs
    ``pip install uavswarm[sb3]``."""
    from uavswarm.learning.env.sb3_view import SwarmSB3VecEnv

    return SwarmSB3VecEnv(env_config(scenario, rule, mode=mode, num_envs=num_envs, **overrides))
