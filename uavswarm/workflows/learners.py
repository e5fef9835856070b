"""What the supervised learners share: fit, save under the configuration's fingerprint, score on
the test set, and plan for evaluation.

- ``algo=knn | rf | xgb``: the paper's protocol, fitted on the rule's discrete data set (the
  paper's rows), or in a world on the world's data set;
- ``algo=knn_cont | rf_cont | xgb_cont``: the same learners fitted on drawn scenes of the paper's
  world (continuous starts, the jammer anywhere on its line) planned by the teacher (CMA-ES under
  ``teacher=auto``), in canonical UAV order so that one row stands for every ordering: the data
  set PPO's behaviour cloning learns from (:func:`drawn_world`)."""

from __future__ import annotations

import dataclasses
import os
import time

import torch

from uavswarm._checks import check_by_rule
from uavswarm._io import found_or_built
from uavswarm.learning.sl import SLConfig, SwarmRegressor
from uavswarm.workflows import artifacts
from uavswarm.workflows.evaluation import Plan

#: the polish's values that differ by rule (measured: docs/learning.md)
POLISH_BY_RULE = {"rule2": {"budget": 2000}, "rule3": {"budget": 800}}


@dataclasses.dataclass(frozen=True)
class DrawnFields:
    """What a learner fitted on drawn scenes adds to its settings: how many scenes its data set
    draws (PPO's ``bc_scenes`` by default, so that the two share one data set), and the polish
    of its ``+polish`` row: a CMA-ES that starts from the learner's plan (its ``+meet`` plan
    under rules 1-2; the learned plan as a warm start; under rules 2-3 through the ``cmaes``
    row's repair, so it is feasible), with per collision rule the values that differ
    (``polish_by_rule``: "rule1" .. "rule3" -> {"budget" | "sigma0": value})."""

    scenes: int = 4000
    #: evaluations of the polish per scene (0: no ``+polish`` row under any rule)
    polish_budget: int = 200
    #: its initial step, as a share of the gene box (the search stays near the learner's plan)
    polish_sigma0: float = 0.02
    #: the rules' values that differ ("rule1" .. "rule3" -> {"budget" | "sigma0": value}; a budget of 0:
    #: no row under that rule)
    polish_by_rule: dict = dataclasses.field(default_factory=lambda: dict(POLISH_BY_RULE))

    def check_drawn(self) -> None:
        if isinstance(self.scenes, bool) or not isinstance(self.scenes, int) or self.scenes < 1:
            raise ValueError(f"scenes: expected an int >= 1 (drawn training scenes), got {self.scenes!r}")
        object.__setattr__(
            self, "polish_by_rule", check_by_rule(self.polish_by_rule, ("budget", "sigma0"), "polish_by_rule")
        )
        for rule in (1, 2, 3):
            mine = self.polish_by_rule.get(f"rule{rule}", {})

            def name(k: str) -> str:
                return f"polish_by_rule.rule{rule}.{k}" if k in mine else f"polish_{k}"

            b, sig = self.polish_for(rule)
            if isinstance(b, bool) or not isinstance(b, int) or b < 0 or 0 < b < POLISH_POPULATION:
                raise ValueError(
                    f"{name('budget')}: expected 0 (no +polish row) or an int >= {POLISH_POPULATION} (evaluations "
                    f"per scene, one CMA-ES population of {POLISH_POPULATION} at least), got {b!r}"
                )
            if isinstance(sig, bool) or not isinstance(sig, (int, float)) or not (0 < sig <= 1):
                raise ValueError(
                    f"{name('sigma0')}: expected a number in (0, 1] (a share of the gene box), got {sig!r}"
                )

    def polish_for(self, rule: int) -> tuple[int, float]:
        """The polish's (budget, sigma0) under ``rule``: ``polish_budget=0`` turns it off under
        every rule, whatever ``polish_by_rule`` says."""
        if self.polish_budget == 0:
            return 0, self.polish_sigma0
        values = {
            "budget": self.polish_budget,
            "sigma0": self.polish_sigma0,
            **self.polish_by_rule.get(f"rule{rule}", {}),
        }
        return values["budget"], values["sigma0"]


_DRAWN_KEYS = tuple(f.name for f in dataclasses.fields(DrawnFields))
#: what only the +polish row reads (not the model's key: the model is the same)
_POLISH_KEYS = ("polish_budget", "polish_sigma0", "polish_by_rule")
#: the polish's CMA-ES population
POLISH_POPULATION = 10


def sl_config(run, learner: str, algo: str | None = None, rule: int | None = None) -> SLConfig:
    """The learner's settings from the parameters of ``algo`` (default: the learner itself; e.g.
    ``knn_cont`` for the KNN fitted on drawn scenes), with those its ``by_rule`` sets for ``rule``."""
    p = run.params_for(algo or learner)
    params = dataclasses.asdict(p)
    params.pop("by_rule", None)
    if hasattr(p, "k_for"):  # a k per rule (algo=knn_cont)
        if rule is None:
            raise ValueError(f"sl_config: {algo}'s k differs by rule; name the rule")
        params["k"] = p.k_for(rule)
    return SLConfig(
        learner=learner,
        device="cuda" if run.device.startswith("cuda") else "cpu",
        seed=run.seed,
        **{k: v for k, v in params.items() if k not in _DRAWN_KEYS},
    )


def fit(run, learner: str, rule: int, log, data=None) -> tuple[SwarmRegressor, str]:
    """Fit the learner on the rule's discrete data set (``data``, loaded when None) and save it;
    returns (model, path)."""
    data = artifacts.training_set(run, rule, log) if data is None else data
    data.check_world(run.world())
    path = artifacts.model_path(run, learner, rule, data)
    log(f"[{learner}] fitting on {len(data):,} rows ({os.path.basename(data.path)}) for rule {rule}")
    model = SwarmRegressor(sl_config(run, learner)).fit(data, progress=True)
    model.meta["key"] = os.path.basename(path)
    model.save(path)
    log(f"[{learner}] fitted in {model.meta['fit_seconds']:.1f} s -> {path}")
    return model, path


def _saved_model(run, path: str, rule: int) -> SwarmRegressor | None:
    """The model saved at ``path`` (checked against the rule and the run's models), or None."""
    return SwarmRegressor.load(path, expect_rule=rule, expect_world=run.world()) if os.path.exists(path) else None


def load_or_fit(run, learner: str, rule: int, log, small: bool | None = None) -> SwarmRegressor:
    """The trained model of this configuration (found by its fingerprint), fitted first when missing."""
    data_small = run.dataset == "small" or run.eval.quick if small is None else small
    data = artifacts.training_set(run, rule, log, small=data_small)
    path = artifacts.model_path(run, learner, rule, data)

    def build():
        log(f"[{learner}] no trained model at {path}: fitting it with this configuration")
        return fit(run, learner, rule, log, data)[0]

    return found_or_built(
        artifacts.lock_dir(run),
        os.path.basename(path),
        f"the {learner} model of rule {rule}",
        log,
        lambda: _saved_model(run, path, rule),
        build,
    )


# -- worlds beyond the paper ----------------------------------------------------------------------
#: the teacher of a world's data set under teacher=auto: CMA-ES beats the GA in every world's table
WORLD_AUTO_TEACHER = "cmaes"


def world_teacher(run) -> str:
    t = WORLD_AUTO_TEACHER if run.teacher == "auto" else run.teacher
    if t == "exhaustive":
        raise ValueError(
            "teacher=exhaustive: the exhaustive search plans the paper's discrete grid; a data set of "
            "drawn scenes (a world's, or the paper PPO's drawn set, algo.bc_drawn_rules) is taught by ga or cmaes"
        )
    return t


def world_dataset_path(run, rule: int, world=None) -> tuple[str, dict]:
    """Where the data set of this rule of ``world`` (default: the run's world scenario; the
    paper PPO's drawn set passes ``WorldConfig.paper``) lives, and the spec its name fingerprints."""
    from uavswarm._fingerprint import fingerprint

    w = run.scenario_params if world is None else world
    teacher = world_teacher(run)
    world = {
        k: v
        for k, v in w.to_dict().items()
        if k not in ("scenes", "inputs", "label", "jammer_obs", "bearing_noise_deg")
    }
    from uavswarm.planners.optimize import planner_to_dict

    spec = {
        "world": world,
        "rule": rule,
        "teacher": teacher,
        "seed": run.seed,
        "models": run.world(),
        "planner": planner_to_dict(artifacts.planner_of(run, teacher, rule)),
    }
    name = f"{w.label}_rule{rule}_{teacher}-{fingerprint(spec, 10)}.npz"
    return os.path.join(run.artifacts_dir, "worlds", name), spec


def world_model_path(run, learner: str, rule: int, world=None, algo: str | None = None) -> str:
    """Where the model of ``learner`` (with the parameters of ``algo``, default the learner's)
    fitted on the rule's data set of ``world`` (default: the run's world scenario) lives."""
    from uavswarm._fingerprint import fingerprint

    algo = algo or learner
    data_path, _ = world_dataset_path(run, rule, world)
    key = fingerprint(
        {
            "learner": learner,
            "params": {k: v for k, v in dataclasses.asdict(run.params_for(algo)).items() if k not in _POLISH_KEYS},
            "seed": run.seed,
            "dataset": os.path.basename(data_path),
        },
        10,
    )
    label = (run.scenario_params if world is None else world).label
    return os.path.join(run.artifacts_dir, "models", f"{label}_{algo}_rule{rule}-{key}.pkl")


def world_training_set(run, rule: int, log, world=None):
    """The data set of the rule of ``world`` (default: the run's world scenario), found by its
    fingerprint, else made: drawn scenes taught by the planner, resumable from ``<path>.parts/``."""
    from uavswarm.learning.world_datasets import WorldDataset, world_dataset

    path, _ = world_dataset_path(run, rule, world)
    w, teacher = (run.scenario_params if world is None else world), world_teacher(run)

    def build():
        log(f"[world] building {path}: {w.train_scenes} scenes of {w.label} taught by {teacher} (rule {rule})")
        return world_dataset(
            w,
            rule,
            artifacts.planner_of(run, teacher, rule),
            rows=w.train_scenes,
            radio=run.radio,
            geometry=run.geometry,
            seed=run.seed,
            links=run.links,
            continuous_rule3=run.continuous_rule3,
            path=path,
            teacher=teacher,
        )

    return found_or_built(
        artifacts.lock_dir(run),
        os.path.basename(path),
        f"the {w.label} data set of rule {rule}",
        log,
        lambda: WorldDataset.load(path) if os.path.exists(path) else None,
        build,
    )


def _train_world(run, learner: str, run_dir: str, log) -> dict:
    from uavswarm.problems.metrics import plan_metrics
    from uavswarm.workflows.scenarios.world import problems

    data = world_training_set(run, run.rule, log)
    path = world_model_path(run, learner, run.rule)
    log(f"[{learner}] fitting on {len(data):,} scenes of {run.scenario_params.label} for rule {run.rule}")
    model = SwarmRegressor(sl_config(run, learner)).fit_world(data, progress=True)
    model.meta["key"] = os.path.basename(path)
    model.save(path)
    prob = problems(run, run.rule)
    finals, per = model.plan_world(prob)
    s = plan_metrics(prob, finals, seconds=per * prob.n_scenarios)["summary"]
    log(
        f"[{learner}] {run.scenario_params.label} rule {run.rule} on its test scenes: mean F {s['fitness_mean']:.3e}, "
        f"collisions {s['collision_pct']:.1f} % -> {path}"
    )
    return {"model": path, "fit_s": model.meta["fit_seconds"], **{"test_" + k: v for k, v in s.items()}}


def make_plan_problem(learner: str):
    """A world's rows: the model fitted on that world's data set (``python train.py algo=<learner>
    scenario=<label> rule=R``) and, under rules 2-3, the same through the safety layer;
    None when no such model exists (the row is left out and the command named)."""

    def plan_problem(run, prob):
        if run.scenario != "world":
            raise ValueError(f"{learner} plans a world's problems with scenario=world (a preset)")
        path = world_model_path(run, learner, prob.rule)
        if not os.path.exists(path):
            return None
        from uavswarm.workflows.config import world_dict

        world = world_dict(run.radio, run.scenario_params.geometry(run.geometry), run.links, run.continuous_rule3)
        model = SwarmRegressor.load(
            path, expect_rule=prob.rule, expect_world=world
        )  # the world's (scaled, 3-D) geometry
        out = {learner: Plan(*model.plan_world(prob))}
        if run.eval.repair and prob.rule > 1:
            out[learner + "+repair"] = Plan(*model.plan_world(prob, repair=True))
        return out

    return plan_problem


def make_train(learner: str):
    def train(run, run_dir: str, log) -> dict:
        if run.scenario == "world":
            return _train_world(run, learner, run_dir, log)
        model, path = fit(run, learner, run.rule, log)
        model.save(os.path.join(run_dir, os.path.basename(path)))
        test = artifacts.test_set(run, run.rule, log)
        from uavswarm.learning.sl import evaluate_learner

        s = evaluate_learner(model, test)["summary"]
        log(
            f"[{learner}] rule {run.rule} on the test set: mean F {s['fitness_mean']:.3e}, "
            f"collisions {s['collision_pct']:.1f} %"
        )
        return {"model": path, "fit_s": model.meta["fit_seconds"], **{"test_" + k: v for k, v in s.items()}}

    return train


def make_plan(learner: str):
    def plan(ctx) -> dict:
        model = load_or_fit(ctx.run, learner, ctx.rule, ctx.log)
        model.check_features(ctx.test.feature_names)
        out = {}
        finals, per = model.plan(ctx.problem)
        out[learner] = Plan(finals, per)
        if ctx.repair_rows:
            out[learner + "+repair"] = Plan(*model.plan(ctx.problem, repair=True))
        return out

    return plan


# -- learners fitted on drawn scenes of the paper's world (algo=knn_cont | rf_cont | xgb_cont) -----
#: drawn scenes of the small data set (``dataset=small`` or ``eval.quick``), as the paper learners'
#: small discrete sets stand in for the full ones
SMALL_DRAWN_SCENES = 500


def drawn_world(run, algo: str):
    """The paper's world (``WorldConfig.paper`` under the run's geometry) with the ``scenes`` of
    ``algo``'s parameters (at most :data:`SMALL_DRAWN_SCENES` under ``dataset=small`` or
    ``eval.quick``): the world whose drawn, teacher-planned scenes the learner is fitted on."""
    from uavswarm.problems.worlds import WorldConfig

    scenes = run.params_for(algo).scenes
    if run.dataset == "small" or run.eval.quick:
        scenes = min(scenes, SMALL_DRAWN_SCENES)
    return WorldConfig.paper(run.geometry, train_scenes=scenes)


def load_or_fit_drawn(run, learner: str, algo: str, rule: int, log) -> SwarmRegressor:
    """The model of ``algo`` (``learner`` fitted on the rule's drawn data set of the paper's world),
    found by its fingerprint, else fitted (the data set made first when missing) and saved."""
    world = drawn_world(run, algo)
    path = world_model_path(run, learner, rule, world, algo)

    def build():
        data = world_training_set(run, rule, log, world)
        log(f"[{algo}] fitting {learner} on {len(data):,} drawn scenes of the paper's world for rule {rule}")
        model = SwarmRegressor(sl_config(run, learner, algo, rule)).fit_world(data)
        model.meta["key"] = os.path.basename(path)
        model.save(path)
        log(f"[{algo}] fitted in {model.meta['fit_seconds']:.1f} s -> {path}")
        return model

    return found_or_built(
        artifacts.lock_dir(run),
        os.path.basename(path),
        f"the {algo} model of rule {rule}",
        log,
        lambda: _saved_model(run, path, rule),
        build,
    )


def drawn_rows(run, learner: str, algo: str, rule: int, problem, log, repair: bool) -> dict:
    """The rows of ``algo`` (``learner`` fitted on drawn scenes) on any of the paper world's
    problems: ``<algo>``, under rules 2-3 ``<algo>+repair`` (with ``repair``), under rules 1-2
    ``<algo>+meet`` (:func:`met`), and ``<algo>+polish`` unless the rule's polish budget is 0
    (:func:`polished`, from the last of the others)."""
    model = load_or_fit_drawn(run, learner, algo, rule, log)
    out = {algo: Plan(*model.plan_world(problem))}
    if repair and rule > 1:
        out[algo + "+repair"] = Plan(*model.plan_world(problem, repair=True))
    if rule < 3:
        out[algo + "+meet"] = met(run, rule, problem, list(out.values())[-1])
    if run.params_for(algo).polish_for(rule)[0]:
        out[algo + "+polish"] = polished(run, algo, rule, problem, list(out.values())[-1])
    return out


def cmaes_repair(run, rule: int) -> int:
    """The push-apart rounds the ``cmaes`` row scores its candidates through under ``rule``
    (0 under rule 1), which the +meet and +polish rows score theirs through too."""
    return run.params_for("cmaes").for_rule(rule).repair if rule > 1 else 0


def met(run, rule: int, problem, start: Plan) -> Plan:
    """The ``+meet`` row of a learned plan ``start`` under rules 1-2 (the drawn learners' and
    PPO's): its closest passes made exact (:func:`uavswarm.planners.seeds.meet`), scored
    through the ``cmaes`` row's repair under rule 2 (it keeps ``start`` where no pass beats
    it); its time per decision is the learner's plus the decoding's."""
    from uavswarm.planners.scenarios import candidate_finals, candidate_score
    from uavswarm.planners.seeds import meet

    t0 = time.perf_counter()
    repair = cmaes_repair(run, rule)
    finals = candidate_finals(problem, meet(problem, start.finals, candidate_score(repair)), repair)
    return Plan(finals, start.seconds_per_decision + (time.perf_counter() - t0) / max(1, problem.n_scenarios))


def polished(run, algo: str, rule: int, problem, start: Plan) -> Plan:
    """The ``+polish`` row of ``algo``: a CMA-ES of the rule's polish budget per scene from the
    learner's plan ``start`` (its ``+meet`` plan under rules 1-2, its ``+repair`` plan under
    rule 3), through the ``cmaes`` row's repair under rules 2-3; never below ``start``. Each
    distinct scene is polished once (the test set's 24 orderings of a scene: the learner plans
    them alike, in its canonical numbering) and its plan renumbered for the others. Its time per
    decision is the learner's plus the polish's per distinct scene."""
    from uavswarm.planners.cmaes import CMAESConfig
    from uavswarm.planners.exhaustive import relabelled, relabellings
    from uavswarm.planners.optimize import HybridConfig
    from uavswarm.planners.scenarios import progressing

    budget, sigma0 = run.params_for(algo).polish_for(rule)
    cfg = HybridConfig(
        stages=(CMAESConfig(budget=budget, population=POLISH_POPULATION, sigma0=sigma0, restarts="none"),),
        repair=cmaes_repair(run, rule),
    )
    t0 = time.perf_counter()
    first, order, rep_of = relabellings(problem)
    sub = problem.subset(first)
    gen = torch.Generator(device=problem.starts.device).manual_seed(run.seed)
    sol = progressing(sub, cfg, generator=gen, seed_finals=start.finals[first], dtype=problem.starts.dtype)
    finals = relabelled(sol.finals.to(problem.starts.device), first, order, rep_of)
    return Plan(finals, start.seconds_per_decision + (time.perf_counter() - t0) / max(1, len(first)))


def make_drawn(learner: str, algo: str):
    """(train, plan) of ``algo``: ``learner`` fitted on drawn scenes of the paper's world.
    ``plan(ctx)`` gives its rows (``<algo>`` and, under rules 2-3, ``<algo>+repair``) on any of
    the paper world's problems: the test set's, or a held-out set's."""

    def plans(run, rule: int, problem, log, repair: bool) -> dict:
        return drawn_rows(run, learner, algo, rule, problem, log, repair)

    def train(run, run_dir: str, log) -> dict:  # scenario=progressing only (the registry's entry)
        from uavswarm.problems.metrics import plan_metrics

        model = load_or_fit_drawn(run, learner, algo, run.rule, log)
        model.save(os.path.join(run_dir, model.meta["key"]))
        prob, _ = artifacts.test_set(run, run.rule, log).to_problem()
        out = {"model": model.meta["key"], "fit_s": model.meta["fit_seconds"]}
        for name, p in plans(run, run.rule, prob, log, True).items():
            s = plan_metrics(prob, p.finals)["summary"]
            log(
                f"[{name}] rule {run.rule} on the test set: mean F {s['fitness_mean']:.3e}, "
                f"collisions {s['collision_pct']:.1f} %"
            )
            out.update({f"test_{name}_{k}": v for k, v in s.items()})
        return out

    def plan(ctx) -> dict:
        return plans(ctx.run, ctx.rule, ctx.problem, ctx.log, ctx.run.eval.repair)

    return train, plan
