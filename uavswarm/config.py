"""uavswarm.config: typed run configuration, built from a plain mapping (e.g. a Hydra config).

The Hydra files under ``conf/`` only hold values; this module checks them and turns them into
the library's own dataclasses (``RadioConfig``, ``GAConfig``, ``SLConfig``, ``PPOConfig``, ...),
so that a typo or a bad value fails at start-up with a message that names it, and so that the
library stays usable without Hydra (``build_run_config({...})`` takes any mapping).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Mapping

import torch

from .antenna import pattern_from_name
from .ga import GAConfig
from .geometry import check_rule
from .radio import RadioConfig
from .rl import PPOConfig
from .sl import SLConfig

__all__ = ["ALGORITHMS", "SCENARIOS", "RunConfig", "build_run_config", "from_hydra", "ConfigError", "make_dataclass_from"]

#: the rules on which PPO trains inside the safety layer when ``algo.safety_rules`` is not given
DEFAULT_SAFETY_RULES = (3,)
ALGORITHMS = ("ga", "knn", "rf", "xgb", "ppo", "random", "null_to_jammer")
SCENARIOS = ("static_antenna", "static_formation", "progressing", "mission", "adaptive")


class ConfigError(ValueError):
    """A configuration value is missing, unknown or out of range (the message names it)."""


def make_dataclass_from(cls, values: Mapping[str, Any], where: str):
    """cls(**values), with unknown keys and bad values reported against ``where``."""
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - names)
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {unknown}; expected some of {sorted(names)}")
    kw = {}
    for f in dataclasses.fields(cls):
        if f.name in values:
            v = values[f.name]
            kw[f.name] = tuple(v) if isinstance(v, list) else v
    try:
        return cls(**kw)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{where}: {exc}") from None


@dataclass
class RunConfig:
    """Everything an entry point needs, validated."""

    algo: str
    algo_params: dict
    scenario: str
    scenario_params: dict
    rule: int
    seed: int
    device: str
    dtype: torch.dtype
    radio: RadioConfig
    out_dir: str
    artifacts_dir: str
    dataset: str = "full"
    #: run the radio kernel through torch.compile (radio.set_compile) for the whole job
    compile: bool = False
    eval: dict = field(default_factory=dict)
    ga: GAConfig = field(default_factory=GAConfig)
    sl: SLConfig | None = None
    ppo: PPOConfig | None = None


def _radio(radio: Mapping, antenna: Mapping | None) -> RadioConfig:
    radio = dict(radio)
    preset = radio.pop("preset", None)
    if preset not in RadioConfig.PRESETS:
        raise ConfigError(f"radio.preset: unknown radio preset {preset!r}; expected one of {list(RadioConfig.PRESETS)}")
    kw = {}
    if antenna:
        antenna = dict(antenna)
        name = antenna.pop("pattern", None)
        try:
            kw["uav_antenna"] = pattern_from_name(name, **antenna)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"antenna: {exc}") from None
    fields = {f.name for f in dataclasses.fields(RadioConfig)} - {"uav_antenna", "jammer_antenna", "name"}
    unknown = sorted(set(radio) - fields)
    if unknown:
        raise ConfigError(f"radio: unknown key(s) {unknown}; expected some of {sorted(fields)}")
    try:
        return RadioConfig.preset(preset, **radio, **kw)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"radio: {exc}") from None


def build_run_config(cfg: Mapping[str, Any]) -> RunConfig:
    """Validate a composed configuration (a mapping with keys algo, scenario, radio, antenna,
    rule, seed, device, dtype, out_dir, artifacts_dir, eval) and build the typed objects."""
    cfg = dict(cfg)
    rule = cfg.get("rule")
    if isinstance(rule, str) and rule.strip().isdigit():
        rule = int(rule)
    try:
        rule = check_rule(rule)
    except ValueError as exc:
        raise ConfigError(f"rule: {exc}") from None
    algo = dict(cfg.get("algo") or {})
    name = algo.pop("name", None)
    if name not in ALGORITHMS:
        raise ConfigError(f"algo.name: unknown algorithm {name!r}; expected one of {list(ALGORITHMS)}")
    scen = dict(cfg.get("scenario") or {})
    sname = scen.pop("name", None)
    if sname not in SCENARIOS:
        raise ConfigError(f"scenario.name: unknown scenario {sname!r}; expected one of {list(SCENARIOS)}")
    device = str(cfg.get("device", "cpu"))
    if device not in ("cpu", "cuda") and not device.startswith("cuda:"):
        raise ConfigError(f"device: expected 'cpu' or 'cuda[:k]', got {device!r}")
    if device.startswith("cuda") and not torch.cuda.is_available():
        raise ConfigError(f"device: {device!r} asked for, but torch sees no CUDA device")
    dtypes = {"float32": torch.float32, "float64": torch.float64}
    if cfg.get("dtype", "float32") not in dtypes:
        raise ConfigError(f"dtype: expected one of {list(dtypes)}, got {cfg.get('dtype')!r}")
    seed = cfg.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool):
        raise ConfigError(f"seed: expected an int, got {seed!r}")
    run = RunConfig(
        algo=name, algo_params=algo, scenario=sname, scenario_params=scen, rule=rule, seed=seed, device=device,
        dtype=dtypes[cfg.get("dtype", "float32")], radio=_radio(cfg.get("radio") or {"preset": "standard"}, cfg.get("antenna")),
        out_dir=str(cfg.get("out_dir", "results")), artifacts_dir=str(cfg.get("artifacts_dir", "artifacts")),
        dataset=str(cfg.get("dataset", "full")), eval=dict(cfg.get("eval") or {}),
    )
    run.compile = cfg.get("compile", False)
    if not isinstance(run.compile, bool):
        raise ConfigError(f"compile: expected true or false, got {run.compile!r}")
    if run.dataset not in ("full", "small"):
        raise ConfigError(f"dataset: expected 'full' or 'small', got {run.dataset!r}")
    eval_keys = {"rules", "algorithms", "repair", "test_inputs", "max_inputs", "small_ppo_iterations", "small_ppo_envs",
                 "figures"}
    extra = sorted(set(run.eval) - eval_keys)
    if extra:
        raise ConfigError(f"eval: unknown key(s) {extra}; expected some of {sorted(eval_keys)}")
    for r in run.eval.get("rules", []):
        try:
            check_rule(r)
        except ValueError as exc:
            raise ConfigError(f"eval.rules: {exc}") from None
    bad = sorted(set(run.eval.get("algorithms", [])) - set(ALGORITHMS))
    if bad:
        raise ConfigError(f"eval.algorithms: unknown algorithm(s) {bad}; expected some of {list(ALGORITHMS)}")
    ga_keys = {f.name for f in dataclasses.fields(GAConfig)}
    if name == "ga":
        run.ga = make_dataclass_from(GAConfig, {k: v for k, v in algo.items() if k in ga_keys}, "algo(ga)")
        extra = sorted(set(algo) - ga_keys - {"task", "shard", "num_shards", "kind"})
        if extra:
            raise ConfigError(f"algo(ga): unknown key(s) {extra}")
        if algo.get("task", "scenario") not in ("scenario", "dataset"):
            raise ConfigError(f"algo.task: expected 'scenario' or 'dataset', got {algo.get('task')!r}")
    elif name in ("knn", "rf", "xgb"):
        run.sl = make_dataclass_from(SLConfig, {**algo, "learner": name,
                                                "device": "cuda" if device.startswith("cuda") else "cpu"}, f"algo({name})")
    elif name == "ppo":
        keys = {f.name for f in dataclasses.fields(PPOConfig)}
        env_keys = {"num_envs", "bc", "bc_rows", "safety_rules"}
        extra = sorted(set(algo) - keys - env_keys)
        if extra:
            raise ConfigError(f"algo(ppo): unknown key(s) {extra}; expected some of {sorted(keys | env_keys)}")
        rules = algo.get("safety_rules", list(DEFAULT_SAFETY_RULES))
        if not (isinstance(rules, (list, tuple)) and all(isinstance(r, int) and r in (1, 2, 3) for r in rules)):
            raise ConfigError(f"algo.safety_rules: expected a list of collision rules (1, 2, 3), got {rules!r}")
        run.ppo = make_dataclass_from(PPOConfig, {k: v for k, v in algo.items() if k in keys}, "algo(ppo)")
    elif name == "random":
        extra = sorted(set(algo) - {"nulls"})
        if extra or algo.get("nulls", "jammer") not in ("jammer", "random"):
            raise ConfigError(f"algo(random): expected only nulls: jammer|random, got {algo}")
    elif algo:
        raise ConfigError(f"algo(null_to_jammer): takes no parameters, got {sorted(algo)}")
    return run


def from_hydra(cfg) -> RunConfig:
    """The entry points' one way in: a Hydra DictConfig -> RunConfig; on a bad value it prints
    ``configuration error: ...`` (naming the key) and exits with status 2."""
    import sys

    from omegaconf import OmegaConf

    try:
        return build_run_config(OmegaConf.to_container(cfg, resolve=True))
    except ConfigError as exc:
        print(f"configuration error: {exc}", file=sys.stderr)
        sys.exit(2)
