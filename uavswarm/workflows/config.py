"""uavswarm.workflows.config: the one run configuration, built from a plain mapping (e.g. a Hydra config).

The Hydra files under ``conf/`` only hold values; :func:`build_run_config` checks every key and
turns them into the library's own objects (``RadioConfig`` with its antenna, ``GeometryConfig``,
the algorithm's and the scenario's parameter dataclasses from :mod:`uavswarm.workflows.registry`, an
:class:`EvalConfig`), so that a typo or a bad value fails at start-up with a message that names
it, and so that the library stays usable without Hydra (``build_run_config({...})`` takes any
mapping). The resulting :class:`RunConfig` is what travels to every stage: data sets, test sets,
environment, PPO, learners and evaluation all read their models from it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import torch

from uavswarm._checks import check_device
from uavswarm._fingerprint import fingerprint
from uavswarm.physics.antenna import pattern_from_name
from uavswarm.physics.geometry import GeometryConfig, check_rule
from uavswarm.physics.radio import LINK_MODES, RadioConfig
from uavswarm.threads import parse_threads
from uavswarm.workflows import registry

__all__ = [
    "RunConfig",
    "EvalConfig",
    "build_run_config",
    "from_hydra",
    "check_output_dirs",
    "ConfigError",
    "make_dataclass_from",
    "MAX_SEED",
    "ALGORITHMS",
    "SCENARIOS",
    "TOP_LEVEL_KEYS",
]

ALGORITHMS = tuple(registry.ALGORITHMS)
SCENARIOS = tuple(registry.SCENARIOS)
DTYPES = {"float32": torch.float32, "float64": torch.float64}


#: the largest seed: numpy's legacy and scikit-learn's random_state take 0 .. 2^32 - 1 (torch more)
MAX_SEED = 2**32 - 1


class ConfigError(ValueError):
    """A configuration value is missing, unknown or out of range (the message names it)."""


def make_dataclass_from(cls, values: Mapping[str, Any], where: str):
    """cls(**values), with unknown keys and bad values reported against ``where``."""
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - names)
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {unknown}; expected some of {sorted(names)}")
    kw = {k: _tuples(v) for k, v in values.items()}
    try:
        return cls(**kw)
    except (TypeError, ValueError) as exc:
        msg = str(exc)
        head = msg.replace(":", " ").split(" ", 1)[0]
        if head in names:  # "rules: ..." from the dataclass -> "eval.rules: ..."
            raise ConfigError(f"{where}.{msg}") from None
        raise ConfigError(f"{where}: {msg}") from None


def _tuples(v):
    return tuple(_tuples(x) for x in v) if isinstance(v, (list, tuple)) else v


@dataclass(frozen=True)
class EvalConfig:
    """What ``python evaluate.py`` scores (the ``eval`` section of the Hydra config)."""

    rules: tuple = (1, 2, 3)
    #: the rows (registry entries with ``default_row``)
    algorithms: tuple = registry.DEFAULT_ROWS
    #: supervised learners and PPO also through the collision repair, as separate rows
    repair: bool = True
    #: csv of test inputs (header jammer_x, jammer_y, start_x1, ...); None: the authors' 100
    test_inputs: str | None = None
    #: use only the first k test inputs, and k scenes of each held-out set (tiny runs); None: all
    max_inputs: int | None = None
    #: held-out sets outside the training distribution, every row scored on them too (some of
    #: ``uavswarm.problems.worlds.HELDOUT_SETS``: near, beyond, drawn; tables in
    #: ``<out_dir>/heldout/<name>/``); the paper's scenarios only; []: none
    heldout: tuple = ()
    #: scenes in each held-out set
    heldout_scenes: int = 100
    #: a smoke run: learners fit on the shipped small data sets instead of the full ones
    quick: bool = False
    #: PPO iterations per phase and environments when evaluate.py must train a stand-in policy
    small_ppo_iterations: int = 40
    small_ppo_envs: int = 1024
    figures: bool = True
    #: continue an interrupted evaluation of the same configuration in out_dir (its finished
    #: (rule, algorithm) units are kept); false: clear it and start over
    resume: bool = True
    #: worker processes that evaluate the (rule, algorithm) units side by side, the costliest
    #: first, units that share a data set after the one that builds it (a world: whole rules;
    #: uavswarm.workflows.parallel); "auto": this process's share of the cores; 1: one unit after
    #: another in this process. The rows are the same either way (to the rounding that a thread
    #: count changes)
    jobs: int | str = "auto"

    def __post_init__(self) -> None:
        if not isinstance(self.rules, (list, tuple)) or not self.rules:
            raise ValueError(f"rules: expected a non-empty list of collision rules (1, 2, 3), got {self.rules!r}")
        for r in self.rules:
            try:
                check_rule(r)
            except ValueError as exc:
                raise ValueError(f"rules: {exc}") from None
        if len(set(self.rules)) != len(self.rules):
            raise ValueError(f"rules: each rule once, got {list(self.rules)}")
        if not isinstance(self.algorithms, (list, tuple)) or not self.algorithms:
            raise ValueError(f"algorithms: expected a non-empty list of algorithms, got {self.algorithms!r}")
        bad = [a for a in self.algorithms if a not in registry.ALGORITHMS]
        if bad:
            raise ValueError(f"algorithms: unknown algorithm(s) {bad}; expected some of {list(registry.ALGORITHMS)}")
        if len(set(self.algorithms)) != len(self.algorithms):
            twice = sorted({a for a in self.algorithms if list(self.algorithms).count(a) > 1})
            raise ValueError(f"algorithms: each algorithm once, got {list(self.algorithms)} ({twice} repeated)")
        for key in ("repair", "quick", "figures", "resume"):
            if not isinstance(getattr(self, key), bool):
                raise ValueError(f"{key}: expected true or false, got {getattr(self, key)!r}")
        if self.max_inputs is not None and not (
            isinstance(self.max_inputs, int) and not isinstance(self.max_inputs, bool) and self.max_inputs >= 1
        ):
            raise ValueError(f"max_inputs: expected an int >= 1 or null, got {self.max_inputs!r}")
        from uavswarm.problems.worlds import HELDOUT_SETS

        if not isinstance(self.heldout, (list, tuple)):
            raise ValueError(
                f"heldout: expected a list of held-out sets (some of {list(HELDOUT_SETS)}), got {self.heldout!r}"
            )
        bad = [h for h in self.heldout if h not in HELDOUT_SETS]
        if bad:
            raise ValueError(f"heldout: unknown held-out set(s) {bad}; expected some of {list(HELDOUT_SETS)}")
        if len(set(self.heldout)) != len(self.heldout):
            raise ValueError(f"heldout: each held-out set once, got {list(self.heldout)}")
        for key in ("small_ppo_iterations", "small_ppo_envs", "heldout_scenes"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{key}: expected an int >= 1, got {v!r}")
        if self.test_inputs is not None and not isinstance(self.test_inputs, str):
            raise ValueError(f"test_inputs: expected a csv path or null, got {self.test_inputs!r}")
        if self.jobs != "auto" and (isinstance(self.jobs, bool) or not isinstance(self.jobs, int) or self.jobs < 1):
            raise ValueError(f"jobs: expected 'auto' or an int >= 1, got {self.jobs!r}")


@dataclass
class RunConfig:
    """Everything a stage needs, validated: the algorithm and its parameters, the scenario and
    its parameters, the collision rule, the seed, the device and dtype, the models (radio with
    its antenna, geometry, link mode, rule-3 check), where artefacts and results go, the thread
    policy and the evaluation's settings."""

    algo: str = "ga"
    params: Any = None
    scenario: str = "progressing"
    scenario_params: Any = None
    rule: int = 2
    seed: int = 0
    device: str = "cpu"
    dtype: torch.dtype = torch.float32
    radio: RadioConfig = field(default_factory=lambda: RadioConfig.preset("standard"))
    geometry: GeometryConfig = field(default_factory=GeometryConfig)
    links: str = "routed"
    continuous_rule3: bool = True
    out_dir: str = "results"
    artifacts_dir: str = "artifacts"
    dataset: str = "full"
    #: the planner that teaches the discrete training sets (KNN, RF, XGBoost, behaviour cloning):
    #: "auto" (per rule, AUTO_TEACHER: the measured best), "exhaustive" (the exact optimum on the
    #: grid), "ga" (the paper's), "cmaes"
    teacher: str = "auto"
    #: run the radio kernel through torch.compile (radio.set_compile) for the whole job
    compile: bool = False
    threads: int | str = "auto"
    #: parallel jobs of the launcher on this machine and a per-job core cap (see uavswarm.threads)
    launcher_jobs: int = 1
    launcher_cap: int | None = None
    eval: EvalConfig = field(default_factory=EvalConfig)

    def __post_init__(self) -> None:
        if self.params is None:
            self.params = registry.algorithm(self.algo).params()
        if self.scenario_params is None:
            self.scenario_params = registry.scenario(self.scenario).params()

    # --- the models every stage shares -------------------------------------------------------
    def world(self) -> dict:
        """The radio, geometry, link mode and rule-3 check as a plain dict (artefacts store it)."""
        return world_dict(self.radio, self.geometry, self.links, self.continuous_rule3)

    def world_fingerprint(self) -> str:
        return fingerprint(self.world())

    def teacher_for(self, rule: int) -> str:
        """The planner that teaches the rule's discrete training set (``teacher``, with "auto" resolved)."""
        return AUTO_TEACHER[rule] if self.teacher == "auto" else self.teacher

    def params_for(self, algo: str):
        """The parameters of ``algo`` in this run: the configured ones for ``run.algo``, the
        registry's defaults for the others."""
        return self.params if algo == self.algo else registry.algorithm(algo).params()

    @property
    def dtype_name(self) -> str:
        return {v: k for k, v in DTYPES.items()}[self.dtype]


def world_dict(radio: RadioConfig, geometry: GeometryConfig, links: str, continuous_rule3: bool) -> dict:
    return {
        "radio": radio.to_dict(),
        "geometry": geometry.to_dict(),
        "links": links,
        "continuous_rule3": bool(continuous_rule3),
    }


TOP_LEVEL_KEYS = (
    "algo",
    "scenario",
    "radio",
    "antenna",
    "geometry",
    "links",
    "continuous_rule3",
    "rule",
    "seed",
    "device",
    "dtype",
    "compile",
    "threads",
    "out_dir",
    "artifacts_dir",
    "dataset",
    "teacher",
    "eval",
)
#: the planners that can teach the discrete training sets (registry entries with ``teacher``), or "auto"
TEACHERS = ("auto", *registry.TEACHERS)
#: teacher=auto, per collision rule: the exact grid optimum under rules 1 and 3, the GA under rule 2
#: (the choice and its measurements: docs/notes.md, "Teachers")
AUTO_TEACHER = {1: "exhaustive", 2: "ga", 3: "exhaustive"}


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


def _as_int(value, key: str) -> int:
    if isinstance(value, str) and value.strip().lstrip("-").isdigit():
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"{key}: expected an int, got {value!r}")
    return value


def build_run_config(cfg: Mapping[str, Any], *, launcher_jobs: int = 1, launcher_cap: int | None = None) -> RunConfig:
    """Validate a composed configuration and build the typed objects. Every key is checked:
    unknown ones raise, and so do values that a stage would ignore."""
    cfg = dict(cfg)
    unknown = sorted(set(cfg) - set(TOP_LEVEL_KEYS))
    if unknown:
        raise ConfigError(f"unknown top-level key(s) {unknown}; expected some of {list(TOP_LEVEL_KEYS)}")
    rule = cfg.get("rule", 2)
    if isinstance(rule, str) and rule.strip().isdigit():
        rule = int(rule)
    try:
        rule = check_rule(rule)
    except ValueError as exc:
        raise ConfigError(f"rule: {exc}") from None

    algo = dict(cfg.get("algo") or {"name": "ga"})
    name = algo.pop("name", None)
    try:
        entry = registry.algorithm(name)
    except ValueError as exc:
        raise ConfigError(f"algo.name: {exc}") from None
    if "seed" in algo:
        raise ConfigError(f"algo.seed: the run's seed is the top-level key `seed` (got algo.seed={algo['seed']!r})")
    params = make_dataclass_from(entry.params, algo, f"algo({name})")

    scen = dict(cfg.get("scenario") or {"name": "progressing"})
    sname = scen.pop("name", None)
    try:
        sentry = registry.scenario(sname)
    except ValueError as exc:
        raise ConfigError(f"scenario.name: {exc}") from None
    sparams = make_dataclass_from(sentry.params, scen, f"scenario({sname})")
    if sname not in entry.scenarios:
        raise ConfigError(f"scenario: algo={name} runs under {list(entry.scenarios)}, got scenario={sname}")
    check = getattr(params, "check_scenario", None)  # settings that hold in some scenarios only
    if check is not None:
        try:
            check(sname)
        except ValueError as exc:
            raise ConfigError(f"algo({name}).{exc}") from None
    # a planner running a scenario, or an algorithm that trains in a world (PPO)
    uses_scenario = getattr(params, "task", None) == "scenario" or (sname == "world" and "world" in entry.scenarios)
    if not uses_scenario and sparams != sentry.params():
        changed = sorted(k for k, v in dataclasses.asdict(sparams).items() if v != getattr(sentry.params(), k))
        raise ConfigError(
            f"scenario: {changed} only apply to a planner's algo.task=scenario; algo={name} would ignore them"
        )

    try:
        device = check_device(cfg.get("device", "cpu"))
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    dname = cfg.get("dtype", "float32")
    if dname not in DTYPES:
        raise ConfigError(f"dtype: expected one of {list(DTYPES)}, got {dname!r}")
    if dname == "float64" and not entry.float64:
        raise ConfigError(f"dtype: algo={name} runs in float32 only (its environment and policy), got dtype=float64")
    seed = _as_int(cfg.get("seed", 0), "seed")
    if not 0 <= seed <= MAX_SEED:
        raise ConfigError(
            f"seed: expected an int in [0, {MAX_SEED}] (2^32 - 1: what numpy and scikit-learn seed "
            f"with, and torch accepts), got {seed}"
        )
    links = cfg.get("links", "routed")
    if links not in LINK_MODES:
        raise ConfigError(f"links: expected one of {list(LINK_MODES)}, got {links!r}")
    for key in ("compile", "continuous_rule3"):
        if not isinstance(cfg.get(key, key == "continuous_rule3"), bool):
            raise ConfigError(f"{key}: expected true or false, got {cfg.get(key)!r}")
    try:
        geometry = GeometryConfig.from_dict(dict(cfg.get("geometry") or {}))
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"geometry: {exc}") from None
    dataset = str(cfg.get("dataset", "full"))
    if dataset not in ("full", "small"):
        raise ConfigError(f"dataset: expected 'full' or 'small', got {dataset!r}")
    teacher = cfg.get("teacher", RunConfig.teacher)
    if teacher not in TEACHERS:
        raise ConfigError(f"teacher: expected one of {list(TEACHERS)} (planners of discrete finals), got {teacher!r}")
    try:
        threads = parse_threads(cfg.get("threads", "auto"))
    except ValueError as exc:
        raise ConfigError(f"threads: {exc}") from None
    evc = make_dataclass_from(EvalConfig, dict(cfg.get("eval") or {}), "eval")
    if evc.heldout and sname == "world":
        raise ConfigError(
            f"eval.heldout={list(evc.heldout)}: the held-out sets are scenes of the paper's world, scored "
            "beside the paper's table; a world's table has its own test scenes (scenario.scenes): "
            "give eval.heldout=[] with scenario=world"
        )
    return RunConfig(
        algo=name,
        params=params,
        scenario=sname,
        scenario_params=sparams,
        rule=rule,
        seed=seed,
        device=device,
        dtype=DTYPES[dname],
        radio=_radio(cfg.get("radio") or {"preset": "standard"}, cfg.get("antenna")),
        geometry=geometry,
        links=links,
        continuous_rule3=cfg.get("continuous_rule3", True),
        out_dir=str(cfg.get("out_dir", "results")),
        artifacts_dir=str(cfg.get("artifacts_dir", "artifacts")),
        dataset=dataset,
        teacher=teacher,
        compile=cfg.get("compile", False),
        threads=threads,
        launcher_jobs=launcher_jobs,
        launcher_cap=launcher_cap,
        eval=evc,
    )


def _launcher_share() -> tuple[int, int | None]:
    """(parallel jobs on this machine, per-job core cap) of the Hydra launcher running this job."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    try:
        hc = HydraConfig.get()
    except ValueError:
        return 1, None
    if hc.mode != RunMode.MULTIRUN:
        return 1, None
    launcher = hc.launcher
    target = str(launcher.get("_target_", ""))
    if "Joblib" in target:
        from uavswarm.threads import usable_cores

        n = int(launcher.get("n_jobs", 1) or 1)
        return (usable_cores() if n < 0 else max(1, n)), None
    if "submitit" in target.lower():
        cpus = launcher.get("cpus_per_task")
        return 1, int(cpus) if cpus else None
    return 1, None


#: the folders each entry point writes into, checked before any work (check_output_dirs)
WRITES = {"train": ("artifacts_dir",), "evaluate": ("out_dir", "artifacts_dir")}


def check_output_dirs(run: RunConfig, purpose: str) -> None:
    """Raise ConfigError, naming the key, when a folder the job ``purpose`` ("train" or
    "evaluate") writes into cannot be written: before any work is done that would be lost."""
    from uavswarm._io import check_writable

    for key in WRITES[purpose]:
        try:
            check_writable(getattr(run, key), key)
        except PermissionError as exc:
            raise ConfigError(str(exc)) from None


def _in_multirun() -> bool:
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    try:
        return HydraConfig.get().mode == RunMode.MULTIRUN
    except ValueError:
        return False


def _plain(v):
    return [_plain(x) for x in v] if isinstance(v, (list, tuple)) else v


#: the radio model's keys a command line can set by name (``radio.pl_exponent=3.5``); the other
#: fields (the released code's quirks, the antennas) belong to the presets and the antenna group
RADIO_KEYS = (
    "wavelength_m",
    "bandwidth_hz",
    "uav_power_dbm",
    "jammer_power_dbm",
    "noise_dbm",
    "d0_m",
    "distance_floor_m",
    "pl_d0_db",
    "pl_exponent",
    "min_separation_m",
    "alpha",
    "beta",
    "shadowing_sigma_db",
)
#: the antenna patterns that are options of the ``antenna`` group (their defaults)
ANTENNA_OPTIONS = ("null_steering", "omni", "two_element", "array")


def hydra_nodes() -> dict[tuple[str, str], dict]:
    """(group, option) -> what Hydra composes for it, read from the code (the one source of every
    default; ``conf/`` holds only presets that change some values, such as the worlds of
    ``conf/scenario/`` extending ``world``):

    - ``algo=<name>``, ``scenario=<name>``: the registry entry's name and its parameter
      dataclass's defaults, field by field (``seed`` is the run's, a top-level key);
    - ``radio=<preset>``: the preset's :data:`RADIO_KEYS`;
    - ``antenna=<pattern>``: the pattern's defaults;
    - ``geometry=default`` and ``eval=default``: ``GeometryConfig()`` and ``EvalConfig()``."""
    nodes = {}
    for group, table in (("algo", registry.ALGORITHMS), ("scenario", registry.SCENARIOS)):
        for name, entry in table.items():
            params = entry.params()
            fields = {f.name: _plain(getattr(params, f.name)) for f in dataclasses.fields(params) if f.name != "seed"}
            nodes[group, name] = {"name": name, **fields}
    for preset in RadioConfig.PRESETS:
        full = RadioConfig.preset(preset).to_dict()
        nodes["radio", preset] = {"preset": preset, **{k: full[k] for k in RADIO_KEYS}}
    for pattern in ANTENNA_OPTIONS:
        from uavswarm.physics.antenna import pattern_to_dict

        nodes["antenna", pattern] = _plain(pattern_to_dict(pattern_from_name(pattern)))
    nodes["geometry", "default"] = GeometryConfig().to_dict()
    ev = EvalConfig()
    nodes["eval", "default"] = {f.name: _plain(getattr(ev, f.name)) for f in dataclasses.fields(ev)}
    return nodes


def register_configs() -> None:
    """Register :func:`hydra_nodes` with Hydra's ConfigStore (the entry points do, before composing)."""
    from hydra.core.config_store import ConfigStore

    cs = ConfigStore.instance()
    for (group, name), node in hydra_nodes().items():
        cs.store(group=group, name=name, node=node)


def from_hydra(cfg, purpose: str | None = None) -> RunConfig:
    """The entry points' one way in: a Hydra DictConfig -> RunConfig, with the folders the job
    ``purpose`` ("train" | "evaluate") writes into checked. On a bad value it prints
    ``configuration error: ...`` (naming the key) and exits with status 2; in a sweep
    (``-m``) it raises instead, so the launcher marks this job failed and runs the others
    (Hydra reports the failure when the sweep ends)."""
    import sys

    from omegaconf import OmegaConf

    jobs, cap = _launcher_share()
    try:
        run = build_run_config(OmegaConf.to_container(cfg, resolve=True), launcher_jobs=jobs, launcher_cap=cap)
        if purpose is not None:
            check_output_dirs(run, purpose)
        return run
    except ConfigError as exc:
        print(f"configuration error: {exc}", file=sys.stderr)
        if _in_multirun():
            raise
        sys.exit(2)
