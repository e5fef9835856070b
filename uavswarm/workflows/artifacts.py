"""Where the trained artefacts live, what they are named after, and how a run finds them.

Every artefact is named after a fingerprint of the configuration that made it, and stores that
configuration, so artefacts made under different models never overwrite or stand in for each
other:

    {artifacts}/datasets/{kind}[_small]_rule{r}_{radio}-{spec fingerprint}.npz
    {artifacts}/models/{knn|rf|xgb}_rule{r}_{radio}-{key}.pkl
    {artifacts}/ppo/rule{r}_{radio}-{key}/policy.pt  (+ provenance.json, history.json, reward_curve.png)

A run looks in ``artifacts_dir`` first, then in the package's ``assets/`` (what ships: the small
discrete data sets, the continuous GA test sets and the trained PPO policies of the default
configuration, rebuilt by ``scripts/make_assets.py``), and makes what it finds in neither.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Callable

from uavswarm._fingerprint import fingerprint
from uavswarm._io import ArtifactError, atomic_json, atomic_write, found_or_built
from uavswarm.learning import datasets as ds
from uavswarm.planners.ga import GAConfig
from uavswarm.workflows.config import RunConfig

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ASSETS = os.path.join(ROOT, "assets")
SMALL_RUNS = (0, 12740, 28)  # the shipped small discrete sets: every 28th run (455 runs)


def ga_config(run: RunConfig) -> GAConfig:
    """The GA that makes this run's data sets: the configured one for algo=ga, else the paper's."""
    return run.params.ga_config() if run.algo == "ga" else GAConfig()


def planner_of(run: RunConfig, algo: str, rule: int):
    """The planner configuration of algorithm ``algo`` in this run for a collision rule (its
    Params' ``planner_config``)."""
    return run.params_for(algo).planner_config(rule)


def planner_spec(planner) -> dict | None:
    """DatasetSpec.planner for a teacher: None for a plain GA (the ``ga`` field holds it)."""
    from uavswarm.planners.optimize import planner_to_dict

    if planner is None or isinstance(planner, GAConfig):
        return None
    return planner_to_dict(planner)


def dataset_spec(run: RunConfig, rule: int, kind: str, small: bool = False, planner=None) -> ds.DatasetSpec:
    """The spec of a data set of this run; ``planner``: the teacher (default: the GA)."""
    ga = planner if isinstance(planner, GAConfig) else ga_config(run)
    common = dict(
        rule=rule,
        radio=run.radio,
        geometry=run.geometry,
        links=run.links,
        continuous_rule3=run.continuous_rule3,
        dtype=run.dtype_name,
        seed=run.seed,
        ga=ga,
        planner=planner_spec(planner),
    )
    if kind == "discrete":
        return ds.DatasetSpec(
            kind="discrete", runs=SMALL_RUNS if small else None, chunk_runs=455 if small else 1820, **common
        )
    if kind != "continuous":
        raise ValueError(f"unknown data-set kind {kind!r}; expected 'discrete' or 'continuous'")
    k = run.eval.max_inputs
    return ds.DatasetSpec(
        kind="continuous",
        test_inputs=run.eval.test_inputs,
        chunk_runs=100,
        runs=(0, k, 1) if k is not None else None,
        **common,
    )


def dataset_name(spec: ds.DatasetSpec) -> str:
    small = "_small" if spec.kind == "discrete" and spec.runs is not None else ""
    teacher = "" if spec.teacher == "ga" else f"_{spec.teacher}"
    return f"{spec.kind}{small}{teacher}_rule{spec.rule}_{spec.radio.name}-{spec.fingerprint()[:10]}.npz"


def dataset_path(run: RunConfig, spec: ds.DatasetSpec) -> str:
    return os.path.join(run.artifacts_dir, "datasets", dataset_name(spec))


def shipped_dataset(kind: str, rule: int, small: bool = False, teacher: str = "ga") -> str:
    """The path of a data set shipped in ``assets/`` for the default configuration, planned by
    ``teacher`` (the GA's small and continuous sets, the default teacher's discrete sets)."""
    run = RunConfig(teacher=teacher)
    spec = training_spec(run, rule, small) if kind == "discrete" else dataset_spec(run, rule, kind, small)
    return os.path.join(ASSETS, "datasets", dataset_name(spec))


def find_or_make(run: RunConfig, spec: ds.DatasetSpec, log: Callable, what: str, progress: bool = True) -> ds.GADataset:
    """The data set of ``spec``: from artifacts_dir, from assets/, or generated (resumably) into artifacts_dir."""
    name = dataset_name(spec)

    def found():
        for path in (os.path.join(run.artifacts_dir, "datasets", name), os.path.join(ASSETS, "datasets", name)):
            if os.path.exists(path):
                data = ds.load(path)
                if data.spec.fingerprint() != spec.fingerprint():
                    raise ArtifactError(
                        f"{path!r} holds data-set spec {data.spec.fingerprint()}, its name says "
                        f"{spec.fingerprint()}: delete it to have it made again"
                    )
                return data
        return None

    def build():
        path = os.path.join(run.artifacts_dir, "datasets", name)
        log(f"[data] {what} for rule {spec.rule} is not there yet: generating {path} ({_runs(spec):,} GA runs)")
        ds.generate(spec, path, progress=progress, device=run.device)
        return ds.load(path)

    return found_or_built(lock_dir(run), name, f"{what} for rule {spec.rule}", log, found, build)


def lock_dir(run: RunConfig) -> str:
    """Where the build locks of this run's artefacts live (``<artifacts_dir>/.locks``)."""
    return os.path.join(run.artifacts_dir, ".locks")


def _runs(spec: ds.DatasetSpec) -> int:
    return ds.run_inputs(spec)[0].shape[0]


def training_spec(run: RunConfig, rule: int, small: bool) -> ds.DatasetSpec:
    """The spec of the discrete training set of the rule, planned by the run's teacher."""
    return dataset_spec(run, rule, "discrete", small, planner=planner_of(run, run.teacher_for(rule), rule))


def training_set(run: RunConfig, rule: int, log: Callable = print, small: bool | None = None) -> ds.GADataset:
    """The discrete GA data set for the rule: the full one, or the small one (``dataset=small``
    or ``eval.quick``)."""
    small = (run.dataset == "small") if small is None else small
    spec = training_spec(run, rule, small)
    return find_or_make(
        run, spec, log, f"the {'small' if small else 'full'} discrete data set ({spec.teacher} teacher)"
    )


def test_set(run: RunConfig, rule: int, log: Callable = print) -> ds.GADataset:
    """The continuous GA test set (the authors' 100 inputs x 24 orderings unless eval says otherwise)."""
    return find_or_make(run, dataset_spec(run, rule, "continuous"), log, "the continuous GA test set", progress=True)


# ----------------------------------------------------------------------------------------------
# trained models and policies


def model_key(run: RunConfig, learner: str, data: ds.GADataset) -> str:
    import dataclasses

    return fingerprint(
        {
            "learner": learner,
            "params": dataclasses.asdict(run.params_for(learner)),
            "seed": run.seed,
            "dataset": data.spec.fingerprint(),
            "world": run.world(),
        },
        10,
    )


def model_path(run: RunConfig, learner: str, rule: int, data: ds.GADataset) -> str:
    return os.path.join(
        run.artifacts_dir, "models", f"{learner}_rule{rule}_{run.radio.name}-{model_key(run, learner, data)}.pkl"
    )


def ppo_dir_name(rule: int, radio_name: str, key: str) -> str:
    return f"rule{rule}_{radio_name}-{key}"


def find_ppo(run: RunConfig, rule: int, key: str, prefix: str = "") -> str | None:
    """The folder of a trained policy with this key: in artifacts_dir, else shipped in assets/
    (``prefix``: a world's label and "_", before the paper's folder name)."""
    name = prefix + ppo_dir_name(rule, run.radio.name, key)
    for base in (os.path.join(run.artifacts_dir, "ppo"), os.path.join(ASSETS, "ppo")):
        if os.path.exists(os.path.join(base, name, "policy.pt")):
            return os.path.join(base, name)
    return None


#: what a training's log folder keeps of a trained policy in its artefact folder
POLICY_FILES = ("policy.pt", "history.json", "reward_curve.png", "model_final.pt")


def keep_policy(run: RunConfig, rule: int, key: str, prefix: str, log_dir: str) -> str:
    """Copy a trained policy's files (:data:`POLICY_FILES`) from its log folder into its artefact
    folder, ``<artifacts_dir>/ppo/<prefix><ppo_dir_name>`` (where :func:`find_ppo` looks), each
    written atomically; returns that folder."""
    dest = os.path.join(run.artifacts_dir, "ppo", prefix + ppo_dir_name(rule, run.radio.name, key))
    os.makedirs(dest, exist_ok=True)
    for name in POLICY_FILES:
        with open(os.path.join(log_dir, name), "rb") as src:
            atomic_write(os.path.join(dest, name), lambda f: shutil.copyfileobj(src, f))
    return dest


def write_provenance(folder: str, **info) -> str:
    return atomic_json(os.path.join(folder, "provenance.json"), info)


def train_command(fallback: str) -> str:
    """The command that trains what is being kept: ``python train.py`` and the overrides Hydra
    was given, when this process is train.py's (its typed command, not a guess at it), else
    ``fallback`` (the library called without Hydra)."""
    try:
        from hydra.core.hydra_config import HydraConfig
    except ImportError:  # the library without Hydra
        return fallback
    if not HydraConfig.initialized() or HydraConfig.get().job.name != "train":
        return fallback
    overrides = HydraConfig.get().overrides.task
    return " ".join(["python train.py", *(f'"{o}"' if "[" in o or " " in o else o for o in overrides)])
