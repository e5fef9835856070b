"""Fill assets/best_known.csv: the best plan any planner found, per test scene, model configuration and rule.

    python scripts/best_known.py --scale 10                     # algo=best at 10x its CMA-ES budget, and
                                                                # (rules 1-2) a longer rendezvous search
    python scripts/best_known.py --from results                 # every row of an evaluation's samples
    python scripts/best_known.py --scale 10 radio=released      # Hydra overrides, as evaluate.py takes them

For each rule of ``eval.rules`` it takes the evaluation's test scenes (the GA test set's runs:
the authors' 100 scenes by default), plans them with ``algo=best`` at ``--scale`` times its CMA-ES
budgets (seeds included), and/or re-scores the finals of every row in ``<dir>/samples.npz`` of
an evaluation of the same configuration; every feasible plan that beats a scene's best known one
replaces it (:class:`uavswarm.problems.best_known.BestKnown`). The table only improves, so runs
add up. ``evaluate.py`` then reports each row's gap to it.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)


def score_alone(problem, finals):
    """Each scene's plan scored on its own, in the table's UAV order (by start) and in the
    reverse of it, in float32 and float64: (the lowest of the four fitnesses, feasible under
    all) per scene.

    A plan on a tie of the routed-link rule (a direct link exactly as short as a relayed path)
    is judged by the last bit of its capacities, and torch's vectorised transcendentals round
    an element by its place in the batch, the UAVs' order and the CPU's vector width; long
    searches converge onto such ties. Two UAVs on one point (paths that cross exactly at a
    timeslot, allowed under rules 1-2) have the rounding's bearing, and so the rounding's
    antenna gains: reversing the order turns that bearing by 180 degrees. The lowest of the
    scores is one the plan reaches however it is rounded, so the table stores that."""
    import dataclasses

    import torch

    from uavswarm.problems.epoch import score_finals
    from uavswarm.problems.worlds import canonical_order

    order = canonical_order(problem.starts)
    fit, feas = [], []
    for flip in (False, True):
        o = order.flip(-1) if flip else order
        idx = o.unsqueeze(-1).expand_as(problem.starts)
        starts, fin = problem.starts.gather(1, idx), finals.to(problem.starts.dtype).gather(1, idx)
        f_o, ok_o = [], []
        for i in range(problem.n_scenarios):
            one = dataclasses.replace(problem.subset(slice(i, i + 1)), starts=starts[i : i + 1])
            scores = [
                score_finals(
                    dataclasses.replace(one, starts=one.starts.to(dt), jammer=one.jammer.to(dt)),
                    fin[i : i + 1].to(dt),
                )
                for dt in (torch.float32, torch.float64)
            ]
            f_o.append(min(float(sc.fitness[0]) for sc in scores))
            ok_o.append(all(bool(sc.feasible[0]) for sc in scores))
        fit.append(f_o)
        feas.append(ok_o)
    return np.minimum(*map(np.array, fit)), np.logical_and(*map(np.array, feas))


def rescore(table, run, rules) -> int:
    """Score every stored plan of the run's models again (:func:`score_alone`) and store that F
    (after a change of the scorer); returns how many changed by more than 1e-6."""
    import torch

    from uavswarm.problems.best_known import models_key
    from uavswarm.problems.epoch import EpochProblem

    changed = 0
    for rule in rules:
        models = models_key(run.world(), rule)
        for (m, _), e in table.entries.items():
            if m != models:
                continue
            prob = EpochProblem(
                torch.as_tensor(e["starts"], dtype=torch.float32).view(1, -1, 2),
                torch.as_tensor(e["jammer"], dtype=torch.float32).view(1, 2),
                rule,
                run.radio,
                run.geometry,
                continuous_rule3=run.continuous_rule3,
                links=run.links,
            )
            fit, feas = score_alone(prob, torch.as_tensor(e["finals"], dtype=torch.float32).view(1, -1, 2))
            if not feas[0]:
                raise SystemExit(f"a stored plan of rule {rule} is not feasible under this scorer: {e}")
            if abs(fit[0] - e["fitness"]) > 1e-6 * abs(e["fitness"]):
                changed += 1
            e["fitness"] = float(fit[0])
    return changed


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scale", type=float, default=0.0, help="plan with algo=best at this many times its budget")
    ap.add_argument("--from", dest="sources", action="append", default=[], help="an evaluation's out_dir")
    ap.add_argument("--table", default=None, help="the table (default assets/best_known.csv)")
    ap.add_argument("--rescore", action="store_true", help="score the stored plans again (after a scorer change)")
    ap.add_argument("overrides", nargs="*", help="Hydra overrides, as evaluate.py takes them")
    args = ap.parse_args(argv)
    if args.scale < 0 or (not args.scale and not args.sources and not args.rescore):
        ap.error("give --scale K > 0, --from <an evaluation's out_dir> and/or --rescore")

    import torch
    from hydra import compose, initialize_config_dir

    from uavswarm.planners.cmaes import CMAESConfig
    from uavswarm.planners.exhaustive import relabellings
    from uavswarm.planners.scenarios import candidate_finals, candidate_score, progressing
    from uavswarm.planners.seeds import RENDEZVOUS_KEEP, RENDEZVOUS_ROUNDS, rendezvous
    from uavswarm.problems.best_known import BestKnown, default_best_known_path, models_key, scene_keys
    from uavswarm.problems.epoch import score_finals
    from uavswarm.workflows import artifacts
    from uavswarm.workflows.config import from_hydra, register_configs

    register_configs()
    with initialize_config_dir(config_dir=os.path.join(ROOT, "conf"), version_base="1.3"):
        cfg = compose(config_name="config", overrides=list(args.overrides))
    run = from_hydra(cfg, "evaluate")
    path = args.table or default_best_known_path()
    table = BestKnown.load(path)
    if args.rescore:
        n = rescore(table, run, run.eval.rules)
        table.save(path)
        print(f"[best_known] re-scored the stored plans of this configuration: {n} changed")
    samples = []
    for d in args.sources:
        f = os.path.join(d, "samples.npz")
        if not os.path.exists(f):
            ap.error(f"--from {d!r}: no samples.npz there (an evaluate.py out_dir holds one)")
        samples.append((d, np.load(f)))
    for rule in run.eval.rules if args.scale or samples else ():
        test = artifacts.test_set(run, rule, print)
        prob, _ = test.to_problem(run.dtype)
        models = models_key(test.spec.world(), rule)
        if args.scale:
            first, _, _ = relabellings(prob)
            scenes = prob.subset(first)
            best = run.params_for("best").planner_config(rule)
            stages = tuple(
                dataclasses.replace(st, budget=round(st.budget * args.scale)) if isinstance(st, CMAESConfig) else st
                for st in best.stages
            )
            planner = dataclasses.replace(best, stages=stages)
            t0 = time.perf_counter()
            sol = progressing(scenes, planner, generator=torch.Generator().manual_seed(run.seed), dtype=run.dtype)
            fit, feas = score_alone(scenes, sol.finals)
            n = table.merge(models, rule, scenes.starts, scenes.jammer, sol.finals, fit, feas, f"best x{args.scale:g}")
            print(
                f"[best_known] rule {rule}: algo=best x{args.scale:g} on {scenes.n_scenarios} scenes in "
                f"{time.perf_counter() - t0:.0f} s, mean F {fit.mean():.3e}: "
                f"{n} scene(s) improved",
                flush=True,
            )
            if rule < 3:  # the rendezvous plans, searched longer (rule 3 forbids a meeting)
                t0 = time.perf_counter()
                grid = 1 + round(4 * args.scale**0.5)  # 5 points per axis at the default, 14 at x10
                plans = rendezvous(
                    scenes,
                    run.dtype,
                    scenes.starts.device,
                    candidate_score(planner.repair),
                    grid=grid,
                    keep=2 * RENDEZVOUS_KEEP,
                    rounds=RENDEZVOUS_ROUNDS + 4,
                )[:, 0]
                plans = candidate_finals(scenes, plans, planner.repair)  # the plan its score saw
                fit, feas = score_alone(scenes, plans)
                name = f"rendezvous x{args.scale:g}"
                n = table.merge(models, rule, scenes.starts, scenes.jammer, plans, fit, feas, name)
                print(
                    f"[best_known] rule {rule}: {name} ({grid} points per axis) in "
                    f"{time.perf_counter() - t0:.0f} s, mean F {fit.mean():.3e}: {n} scene(s) improved",
                    flush=True,
                )
        for d, z in samples:
            for key in sorted(k for k in z.files if k.endswith(f"_rule{rule}_trajectories")):
                traj = torch.as_tensor(z[key]).to(prob.starts.dtype)
                if traj.shape[0] != prob.n_scenarios or not torch.allclose(traj[:, 0], prob.starts, atol=1e-4):
                    print(f"[best_known] {d}: {key} is not this configuration's test set; skipped")
                    continue
                # one row per scene: the first of its orderings that is fittest as the batch scored it
                sc = score_finals(prob, traj[:, -1])
                keys, _ = scene_keys(prob.starts, prob.jammer)
                pick = {}
                for i, (k, f, ok) in enumerate(zip(keys, sc.fitness.tolist(), sc.feasible.tolist())):
                    if ok and (k not in pick or f > pick[k][0]):
                        pick[k] = (f, i)
                name = key[: -len(f"_rule{rule}_trajectories")]
                if not pick:  # (random plans under rule 3, say)
                    print(f"[best_known] rule {rule}: {name} from {d}: no feasible plan; skipped", flush=True)
                    continue
                rows = torch.tensor(sorted(i for _, i in pick.values()), dtype=torch.long)
                sub = prob.subset(rows)
                fit, feas = score_alone(sub, traj[rows, -1])
                n = table.merge(models, rule, sub.starts, sub.jammer, traj[rows, -1], fit, feas, name)
                print(f"[best_known] rule {rule}: {name} from {d}: {n} scene(s) improved", flush=True)
        table.save(path)
    print(f"[best_known] {len(table.entries)} scenes in {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
