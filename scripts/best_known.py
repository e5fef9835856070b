"""Fill assets/best_known.csv: the best plan any planner found, per test scene, model configuration and rule.

    python scripts/best_known.py --scale 10                     # algo=best at 10x its CMA-ES budget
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

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)


def score_alone(problem, finals):
    """Each scene's plan scored on its own (a batch of one), as the table's test re-scores it.

    A plan on a tie of the routed-link rule (a direct link exactly as short as a relayed path)
    is judged by the last bit of its capacities, and torch's vectorised transcendentals round
    an element by its place in the batch; long searches converge onto such ties. Scoring
    every plan alone makes the stored F reproducible."""
    import torch

    from uavswarm.problems.epoch import score_finals

    fit, feas = [], []
    for i in range(problem.n_scenarios):
        sc = score_finals(problem.subset(slice(i, i + 1)), finals[i : i + 1].to(problem.starts.dtype))
        fit.append(sc.fitness.double())
        feas.append(sc.feasible)
    return torch.cat(fit).cpu().numpy(), torch.cat(feas).cpu().numpy()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scale", type=float, default=0.0, help="plan with algo=best at this many times its budget")
    ap.add_argument("--from", dest="sources", action="append", default=[], help="an evaluation's out_dir")
    ap.add_argument("--table", default=None, help="the table (default assets/best_known.csv)")
    ap.add_argument("overrides", nargs="*", help="Hydra overrides, as evaluate.py takes them")
    args = ap.parse_args(argv)
    if args.scale < 0 or (not args.scale and not args.sources):
        ap.error("give --scale K > 0 and/or --from <an evaluation's out_dir>")

    import numpy as np
    import torch
    from hydra import compose, initialize_config_dir

    from uavswarm.planners.cmaes import CMAESConfig
    from uavswarm.planners.exhaustive import relabellings
    from uavswarm.planners.scenarios import progressing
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
    samples = []
    for d in args.sources:
        f = os.path.join(d, "samples.npz")
        if not os.path.exists(f):
            ap.error(f"--from {d!r}: no samples.npz there (an evaluate.py out_dir holds one)")
        samples.append((d, np.load(f)))
    for rule in run.eval.rules:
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
                rows = torch.tensor(sorted(i for _, i in pick.values()), dtype=torch.long)
                sub = prob.subset(rows)
                fit, feas = score_alone(sub, traj[rows, -1])
                name = key[: -len(f"_rule{rule}_trajectories")]
                n = table.merge(models, rule, sub.starts, sub.jammer, traj[rows, -1], fit, feas, name)
                print(f"[best_known] rule {rule}: {name} from {d}: {n} scene(s) improved", flush=True)
        table.save(path)
    print(f"[best_known] {len(table.entries)} scenes in {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
