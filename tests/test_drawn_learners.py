"""The learners fitted on drawn scenes of the paper's world (algo=knn_cont | rf_cont | xgb_cont),
the held-out sets outside the training distribution (eval.heldout) and the compressed model files."""

import csv
import gzip
import lzma
import os

import pytest
import torch

from uavswarm._io import ArtifactError
from uavswarm.learning.sl import SLConfig, SwarmRegressor
from uavswarm.physics.geometry import GeometryConfig
from uavswarm.physics.radio import RadioConfig
from uavswarm.problems.metrics import plan_metrics
from uavswarm.problems.worlds import HELDOUT_SETS, heldout_problem
from uavswarm.workflows.config import EvalConfig, build_run_config

RADIO = RadioConfig.preset("standard")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def read_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


# -- the held-out sets --------------------------------------------------------------------------
def test_each_heldout_set_lies_where_it_says():
    geo = GeometryConfig()
    (x0, x1), y = geo.jammer_x_range_m, geo.jammer_y_m  # 0..120 m at 500 m: the training line
    where = {"near": ((x0, x1), y / 2), "beyond": ((x1, 2 * x1 - x0), y), "drawn": ((x0, x1), y)}
    assert set(where) == set(HELDOUT_SETS)
    c = geo.start_cell
    sx0, sx1, sy0, sy1 = c.x_min, c.x_max, c.y_min, c.y_max
    for name, ((lo, hi), jy) in where.items():
        p = heldout_problem(name, 2, RADIO, geo, scenes=300, dtype=torch.float64)
        jx = p.jammer[:, 0]
        assert p.paper_jammer and p.n_scenarios == 300 and p.n_uavs == 4
        assert torch.all(p.jammer[:, 1] == jy) and jx.min() >= lo and jx.max() <= hi
        assert jx.max() - jx.min() > 0.9 * (hi - lo)  # spread over the whole range, not one point
        s = p.starts
        assert s[..., 0].min() >= sx0 and s[..., 0].max() <= sx1 and s[..., 1].min() >= sy0 and s[..., 1].max() <= sy1
        d = torch.cdist(s, s) + torch.eye(4, dtype=s.dtype) * 1e9
        assert d.amin() >= RADIO.min_separation_m
        # the same scenes for every rule, other scenes for another seed
        assert torch.equal(heldout_problem(name, 3, RADIO, geo, scenes=300, dtype=torch.float64).starts, s)
        assert not torch.equal(heldout_problem(name, 2, RADIO, geo, scenes=300, seed=1, dtype=torch.float64).starts, s)
    # the sets do not share their scenes
    near, drawn = (heldout_problem(n, 2, RADIO, geo, scenes=5) for n in ("near", "drawn"))
    assert not torch.equal(near.starts, drawn.starts)


def test_heldout_names_are_checked():
    with pytest.raises(ValueError, match=r"heldout: unknown held-out set\(s\) \['far'\]; expected some of"):
        EvalConfig(heldout=("near", "far"))
    with pytest.raises(ValueError, match="heldout: each held-out set once"):
        EvalConfig(heldout=("near", "near"))
    with pytest.raises(ValueError, match="heldout_scenes: expected an int >= 1, got 0"):
        EvalConfig(heldout_scenes=0)
    with pytest.raises(ValueError, match=r"eval.heldout=\['near'\]: the held-out sets are scenes of the paper's world"):
        build_run_config({"scenario": {"name": "world"}, "eval": {"heldout": ["near"]}})
    with pytest.raises(ValueError, match="unknown held-out set 'far'"):
        heldout_problem("far", 2, RADIO, GeometryConfig(), scenes=2)


# -- learners on drawn scenes -------------------------------------------------------------------
def drawn_run(tmp_path, algo="knn_cont", **params):
    return build_run_config(
        {"algo": {"name": algo, "scenes": 40, **params}, "rule": 3, "artifacts_dir": str(tmp_path / "art")}
    )


def test_a_drawn_learner_learns_ppos_drawn_set_and_plans_every_ordering_alike(tmp_path):
    from uavswarm.workflows.algorithms import ppo
    from uavswarm.workflows.learners import drawn_world, load_or_fit_drawn, world_dataset_path

    run = drawn_run(tmp_path, k=1)
    world = drawn_world(run, "knn_cont")
    assert world.train_scenes == 40 and world.label == "paper"
    # the data set is the one PPO's behaviour cloning learns from with as many drawn scenes
    p = ppo.Params(bc_scenes=40, bc_drawn_rules=(3,))
    assert world_dataset_path(run, 3, world)[0] == world_dataset_path(run, 3, ppo.bc_world(run, 3, p))[0]
    model = load_or_fit_drawn(run, "knn", "knn_cont", 3, log=lambda m: None)
    assert model.meta["rows"] == 40 and model.meta["teacher"] == "cmaes" and model.cfg.k == 1
    prob = heldout_problem("drawn", 3, run.radio, run.geometry, scenes=6)
    finals, _ = model.plan_world(prob)
    perm = torch.tensor([2, 0, 3, 1])
    from uavswarm.problems.epoch import EpochProblem

    swapped = EpochProblem(prob.starts[:, perm], prob.jammer, 3, run.radio, run.geometry)
    assert torch.equal(model.plan_world(swapped)[0], finals[:, perm])  # the same plan, renumbered
    # a second call finds the fitted model by its fingerprint instead of fitting again
    again = load_or_fit_drawn(run, "knn", "knn_cont", 3, log=lambda m: pytest.fail(m))
    assert again.meta["key"] == model.meta["key"]
    # another k is another model; the scenes are the data set's, not the model's own
    other = drawn_run(tmp_path, k=2)
    assert load_or_fit_drawn(other, "knn", "knn_cont", 3, log=lambda m: None).meta["key"] != model.meta["key"]


def test_a_drawn_learners_settings_reach_it_and_bad_ones_are_named(tmp_path):
    from uavswarm.workflows.learners import sl_config

    run = drawn_run(tmp_path, "rf_cont", rf_trees=7, rf_max_depth=5)
    assert sl_config(run, "rf", "rf_cont") == SLConfig(learner="rf", rf_trees=7, rf_max_depth=5)
    with pytest.raises(ValueError, match=r"scenes: expected an int >= 1 \(drawn training scenes\), got 0"):
        drawn_run(tmp_path, scenes=0)
    with pytest.raises(ValueError, match="SLConfig.k must be an int >= 1"):
        drawn_run(tmp_path, k=0)
    with pytest.raises(ValueError, match=r"algo=xgb_cont runs under \['progressing'\], got scenario=mission"):
        build_run_config({"algo": {"name": "xgb_cont"}, "scenario": {"name": "mission"}})


def test_the_drawn_knn_s_k_is_each_rule_s_cross_validated_one_unless_given(tmp_path):
    """By default each rule's model has the k that scripts/knn_cv.py chose for it; ``k`` sets every
    rule's, ``by_rule`` the rules it names; a bad one is refused by name. The fitted model has it."""
    from uavswarm.workflows.algorithms.knn_cont import K_CROSS_VALIDATED
    from uavswarm.workflows.learners import load_or_fit_drawn, sl_config

    auto = drawn_run(tmp_path)
    assert [sl_config(auto, "knn", "knn_cont", r).k for r in (1, 2, 3)] == [K_CROSS_VALIDATED[r] for r in (1, 2, 3)]
    assert len(set(K_CROSS_VALIDATED.values())) == 3  # the rules' choices differ, so the test can tell them apart
    every = drawn_run(tmp_path, k=4)
    assert [sl_config(every, "knn", "knn_cont", r).k for r in (1, 2, 3)] == [4, 4, 4]
    named = drawn_run(tmp_path, k=4, by_rule={"rule3": {"k": 2}})
    assert [sl_config(named, "knn", "knn_cont", r).k for r in (1, 2, 3)] == [4, 4, 2]
    assert load_or_fit_drawn(named, "knn", "knn_cont", 3, log=lambda m: None).model[-1].n_neighbors == 2
    with pytest.raises(ValueError, match="k differs by rule; name the rule"):
        sl_config(auto, "knn", "knn_cont")
    with pytest.raises(ValueError, match=r"by_rule.rule2.k: SLConfig.k must be an int >= 1, got 0"):
        drawn_run(tmp_path, by_rule={"rule2": {"k": 0}})
    with pytest.raises(ValueError, match=r"by_rule.rule1: unknown setting\(s\) \['n'\]"):
        drawn_run(tmp_path, by_rule={"rule1": {"n": 3}})


def test_the_cross_validation_that_chose_k_runs_on_the_training_scenes_only(tmp_path):
    """scripts/knn_cv.py on 40 drawn scenes (5 folds of 8): a share of the teacher's mean F per k
    and fold, each positive (the repaired plans are feasible and every link carries something)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("knn_cv", os.path.join(ROOT, "scripts", "knn_cv.py"))
    knn_cv = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(knn_cv)
    run = drawn_run(tmp_path)
    scores = knn_cv.cross_validate(run, 3, [1, 2])
    assert set(scores) == {1, 2} and all(len(v) == 5 for v in scores.values())
    assert all(0 < x for v in scores.values() for x in v)


def test_the_polish_row_starts_from_the_learners_plan_and_never_falls_below_it(tmp_path):
    """``<algo>+polish``: a short CMA-ES from the learner's plan (+meet under rule 2, else
    +repair). Scene by scene it is at least that plan (feasibility first), feasible under rules
    2-3 by the continuous check, its time the learner's plus the polish's; above the same
    search from the formation plan on the geometric mean (the learned start is the point); the model is the same with
    or without it; 0 turns it off; the rules' budgets differ (``polish_by_rule``)."""
    from uavswarm.planners.cmaes import CMAESConfig
    from uavswarm.planners.optimize import HybridConfig
    from uavswarm.planners.scenarios import progressing
    from uavswarm.problems.epoch import EpochProblem, score_finals
    from uavswarm.workflows.learners import drawn_rows, drawn_world, world_model_path

    def plans(run, rule, prob):
        return drawn_rows(run, "knn", "knn_cont", rule, prob, lambda m: None, True)

    for rule in (2, 3):
        run = build_run_config(
            {"algo": {"name": "knn_cont", "scenes": 40, "k": 1}, "rule": rule, "artifacts_dir": str(tmp_path / "art")}
        )
        prob = heldout_problem("drawn", rule, run.radio, run.geometry, scenes=8)
        rows = plans(run, rule, prob)
        met = ["knn_cont+meet"] if rule == 2 else []  # rule 3 forbids a meeting
        assert list(rows) == ["knn_cont", "knn_cont+repair", *met, "knn_cont+polish"]
        start, pol = rows[(met or ["knn_cont+repair"])[0]], rows["knn_cont+polish"]
        if met:  # the +meet row: never below the +repair plan it decodes, feasible, its time added
            a, b = score_finals(prob, rows["knn_cont+repair"].finals), score_finals(prob, start.finals)
            assert bool(b.feasible.all()) and bool((b.rank_key() >= a.rank_key()).all())
            assert start.seconds_per_decision > rows["knn_cont+repair"].seconds_per_decision
        knn = run.params_for("knn_cont")
        a, b = score_finals(prob, start.finals), score_finals(prob, pol.finals)
        assert bool((b.rank_key() >= a.rank_key() * (1 - 1e-5)).all()) and bool(b.feasible.all())
        assert pol.seconds_per_decision > start.seconds_per_decision
        blind = progressing(
            prob,
            HybridConfig(
                stages=(CMAESConfig(budget=knn.polish_for(rule)[0], population=10, sigma0=0.02, restarts="none"),),
                repair=run.params_for("cmaes").for_rule(rule).repair,
            ),  # the same search from the formation plan
            generator=torch.Generator().manual_seed(0),
        )

        # above it on the mean of log10(1 + F) (on 8 scenes one scene can carry the arithmetic mean:
        # it does under rule 2 on an AVX2 AMD CPU, where the polish is 3.5x the blind search's
        # geometric mean and 0.98x its arithmetic one; under rule 3 there, 1.13x the geometric mean)
        def log_mean(f):
            return float(torch.log10(1 + f.double()).mean())

        assert log_mean(b.fitness) > log_mean(blind.score.fitness)
        # each distinct scene is polished once: a scene numbered otherwise gets its plan, renumbered
        perm = torch.tensor([2, 0, 3, 1])
        both = EpochProblem(torch.cat([prob.starts, prob.starts[:, perm]]), torch.cat([prob.jammer, prob.jammer]), rule)
        twice = plans(run, rule, both)["knn_cont+polish"].finals
        assert torch.equal(twice[8:], twice[:8, perm])
    assert knn.polish_for(1) == (200, 0.02) and knn.polish_for(2)[0] == 2000 and knn.polish_for(3)[0] == 800
    off = drawn_run(tmp_path, polish_budget=0)
    on = drawn_run(tmp_path)
    assert world_model_path(off, "knn", 3, drawn_world(off, "knn_cont"), "knn_cont") == world_model_path(
        on, "knn", 3, drawn_world(on, "knn_cont"), "knn_cont"
    )
    assert "knn_cont+polish" not in plans(off, 3, prob)
    with pytest.raises(ValueError, match=r"polish_budget: expected 0 \(no \+polish row\) or an int >= 10"):
        drawn_run(tmp_path, polish_budget=5)
    with pytest.raises(ValueError, match=r"polish_sigma0: expected a number in \(0, 1\]"):
        drawn_run(tmp_path, polish_sigma0=0.0)
    with pytest.raises(ValueError, match=r"polish_by_rule.rule2.budget: expected 0 \(no \+polish row\) or an int"):
        drawn_run(tmp_path, polish_by_rule={"rule2": {"budget": 3}})
    with pytest.raises(ValueError, match=r"polish_by_rule.rule3: unknown setting\(s\) \['steps'\]"):
        drawn_run(tmp_path, polish_by_rule={"rule3": {"steps": 3}})
    with pytest.raises(ValueError, match=r"polish_by_rule: keys are \['rule1', 'rule2', 'rule3'\], got 'rule4'"):
        drawn_run(tmp_path, polish_by_rule={"rule4": {"budget": 300}})
    lean = drawn_run(tmp_path, polish_by_rule={"rule3": {"budget": 0}})
    assert "knn_cont+polish" not in plans(lean, 3, prob)


def test_models_are_saved_compressed_and_older_plain_files_still_load(tmp_path):
    import pickle

    from uavswarm.learning.world_datasets import world_dataset
    from uavswarm.planners.ga import GAConfig
    from uavswarm.problems.worlds import WorldConfig

    data = world_dataset(
        WorldConfig.paper(),
        2,
        GAConfig(population=6, generations=1),
        rows=30,
        radio=RADIO,
        geometry=GeometryConfig(),
        progress=False,
    )
    model = SwarmRegressor(SLConfig("rf", rf_trees=3)).fit_world(data)
    path = model.save(str(tmp_path / "m.pkl"))
    with open(path, "rb") as f:
        assert f.read(6) == b"\xfd7zXZ\x00"  # xz
    prob = heldout_problem("near", 2, RADIO, GeometryConfig(), scenes=4)
    want = model.plan_world(prob)[0]
    assert torch.equal(SwarmRegressor.load(path, expect_rule=2).plan_world(prob)[0], want)
    with lzma.open(path, "rb") as f:
        blob = pickle.load(f)
    for name, data in (("plain.pkl", pickle.dumps(blob)), ("gz.pkl", gzip.compress(pickle.dumps(blob)))):
        (tmp_path / name).write_bytes(data)  # the formats of earlier versions
        assert torch.equal(SwarmRegressor.load(str(tmp_path / name)).plan_world(prob)[0], want)
    (tmp_path / "cut.pkl").write_bytes(open(path, "rb").read()[:200])
    with pytest.raises(ArtifactError, match="cut.pkl"):
        SwarmRegressor.load(str(tmp_path / "cut.pkl"))


# -- the evaluation's held-out tables -------------------------------------------------------------
def test_evaluate_scores_every_row_on_each_heldout_set_in_its_own_folder(tmp_path):
    from uavswarm.planners.optimize import plan_epoch
    from uavswarm.workflows import artifacts, evaluate

    cfg = {
        "out_dir": str(tmp_path / "out"),
        "artifacts_dir": str(tmp_path / "art"),
        "eval": {
            "rules": [2],
            "max_inputs": 3,
            "quick": True,
            "figures": False,
            "algorithms": ["ga", "random", "null_to_jammer"],
            "heldout": ["beyond"],
        },
    }
    run = build_run_config(cfg)
    evaluate(run, log=lambda m: None)
    folder = tmp_path / "out" / "heldout" / "beyond"
    rows = read_rows(folder / "comparison.csv")
    assert [(r["rule"], r["algorithm"], r["n"]) for r in rows] == [
        ("2", "ga", "3"),
        ("2", "random", "3"),
        ("2", "null_to_jammer", "3"),
    ]
    # the GA row is the GA planning the held-out scenes (not the test set's plans)
    prob = heldout_problem("beyond", 2, run.radio, run.geometry, scenes=3, seed=run.seed)
    sol = plan_epoch(prob, artifacts.planner_of(run, "ga", 2), generator=torch.Generator().manual_seed(run.seed))
    assert float(rows[0]["fitness_mean"]) == pytest.approx(plan_metrics(prob, sol.finals)["summary"]["fitness_mean"])
    main = read_rows(tmp_path / "out" / "comparison.csv")
    assert [r["algorithm"] for r in main] == ["ga", "random", "null_to_jammer"]
    assert main[0]["fitness_mean"] != rows[0]["fitness_mean"]
    assert os.path.exists(folder / "samples.npz")
    # a later run without held-out sets leaves none of the old tables behind
    evaluate(build_run_config({**cfg, "eval": {**cfg["eval"], "heldout": []}}), log=lambda m: None)
    assert not os.path.exists(folder / "comparison.csv")
