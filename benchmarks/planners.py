"""Planners against the paper's GA: quality at equal evaluation budgets and at equal wall time.

On the authors' 100 test scenes (the progressing swarm, finals as genes, everything started from
the formation-keeping plan) under rules 1-3 and the standard and released presets, each planner
plans every scene in one batch:

- ``ga``: the paper's GA (population 50, 50 generations: 2,550 evaluations per scene);
- ``cmaes``: CMA-ES alone from the formation plan (sigma0 = 0.25 of the cell, local restarts);
  ``cmaes+ipop`` the same with IPOP restarts (three searches, lambda 10, 20, 40);
- ``hybrid``: a short GA (10 generations, scaled with the budget), then CMA-ES from the GA's best
  (sigma0 = 0.15, lambda = 20, active), every candidate scored as it is; ``hybrid+polish`` adds
  50 steps of gradient ascent from its best; ``hybrid+repair`` scores every candidate through the
  repair (constraint handling by repair, ``HybridConfig.repair``: ``algo=cmaes``'s rounds for the
  rule) at the same budget, which costs time;
- ``algo=cmaes``: the default of ``algo=cmaes`` for the rule, at its own budget scaled like the
  others (rule 1: the hybrid; rule 2: 5 GA generations, 1,200 evaluations, 15 repair rounds;
  rule 3: CMA-ES alone, 500 evaluations, 40 rounds: about the GA's wall time);
- ``gradient``: multi-start projected Adam alone (8 random starts + the formation plan, 100 steps;
  a step is a forward and a backward pass, counted as 3 evaluations);
- ``ga_time``: the GA with as many generations as fit into ``algo=cmaes``'s wall time;
- ``grid optimum``: the exhaustive search's exact optimum on the 4 x 4 target grid (65,536
  plans; its "x GA" is against the paper-budget GA). Its plans are plans of the continuous
  problem too, so it enters the best known solution of each scene.

The budgets are 2,500 and 25,000 evaluations per scene (``--budgets``). Reported per planner:
mean F, mean log10 F, the share of scenes better than the GA, feasibility (continuous rule-3
check), seconds per decision (batched over the 100 scenes), evaluations/s, and the gap to the
best known solution of each scene (the best any planner found here, at any budget). With
``--exhaustive K`` the discrete grid is checked too: the hybrid and the GA on K discrete runs
against the exact optimum (``uavswarm.planners.exhaustive``: every one of the 16^4 grid plans, timed).
A figure of quality
against evaluations goes to ``--figure``. One command, a table, a JSON line last.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import sys
import time

import torch

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from uavswarm import RadioConfig, set_threads  # noqa: E402
from uavswarm.physics.geometry import check_collisions, interpolate  # noqa: E402
from uavswarm.planners.cmaes import CMAESConfig  # noqa: E402
from uavswarm.planners.exhaustive import plan_count  # noqa: E402
from uavswarm.planners.ga import GAConfig  # noqa: E402
from uavswarm.planners.gradient import GradientConfig, gradient_plan  # noqa: E402
from uavswarm.planners.scenarios import exhaustive_discrete, progressing  # noqa: E402
from uavswarm.problems.epoch import EpochProblem  # noqa: E402
from uavswarm.problems.inputs import (
    default_test_inputs_path,  # noqa: E402
    discrete_runs,
    load_paper_test_inputs,
)
from uavswarm.workflows.algorithms.cmaes import Params as CMAESParams  # noqa: E402

GRAD_EVALS_PER_STEP = 3  # a forward and a backward pass


def hybrid(budget: int, polish: bool = False, repair: int = 0):
    """A short GA, then CMA-ES from its best (``algo=cmaes``'s rule-1 settings), its GA warm start
    and CMA-ES budget scaled to ``budget``; ``repair`` rounds of the repair per candidate."""
    p = CMAESParams().for_rule(1)
    gens = max(1, round(p.ga_generations * budget / 2500))
    return dataclasses.replace(p, budget=budget + 50, ga_generations=gens, polish=polish, repair=repair).planner_config(
        1
    )


def algo_cmaes(budget: int, rule: int):
    """``algo=cmaes``'s default planner for the rule, its budget (and GA warm start) scaled by budget / 2,500."""
    p = CMAESParams().for_rule(rule)
    scale = budget / 2500
    gens = max(1, round(p.ga_generations * scale)) if p.ga_generations else 0
    return dataclasses.replace(p, budget=round(p.budget * scale), ga_generations=gens).planner_config(rule)


def planners(budget: int, rule: int) -> dict:
    """Planner configurations at about ``budget`` evaluations per scene (``algo=cmaes`` at its own)."""
    scale = budget / 2500
    gens = max(1, round(50 * scale))
    steps = max(10, round(100 * scale / 1.0))
    starts = max(1, round(budget / (steps * GRAD_EVALS_PER_STEP)) - 1)
    out = {
        "ga": GAConfig(generations=gens),
        "cmaes": CMAESConfig(budget=budget),
        "cmaes+ipop": CMAESConfig(budget=budget, restarts="ipop"),
        "hybrid": hybrid(budget),
        "hybrid+polish": hybrid(budget, polish=True),
        "hybrid+repair": hybrid(budget, repair=CMAESParams().for_rule(rule).repair),
        "gradient": GradientConfig(starts=starts, steps=steps),
        "algo=cmaes": algo_cmaes(budget, rule),
    }
    seen = []  # the same configuration once (rule 1: no repair, algo=cmaes is the hybrid)
    for name, cfg in list(out.items()):
        if any(cfg == other for other in seen):
            del out[name]
        else:
            seen.append(cfg)
    return out


def eval_axis(cfg, n_genes: int = 8) -> list[int]:
    """Evaluations per scene spent at each entry of an optimiser's history."""
    if isinstance(cfg, GAConfig):
        return [cfg.population * (g + 1) for g in range(cfg.generations + 1)]
    if isinstance(cfg, CMAESConfig):
        if cfg.restarts == "ipop":  # lambda doubles from one segment to the next
            per, lam, out = cfg.ipop_generations(n_genes), cfg.lam(n_genes), [1]
            for g in range(cfg.generations(n_genes)):
                out.append(out[-1] + lam * 2 ** (g // per))
            return out
        return [1 + cfg.lam(n_genes) * g for g in range(cfg.generations(n_genes) + 1)]
    out = []
    for st in cfg.stages:
        off = out[-1] if out else 0
        out += [off + e for e in eval_axis(st, n_genes)]
    return out


def run_planner(prob: EpochProblem, cfg, seed: int = 0) -> dict:
    g = torch.Generator().manual_seed(seed)
    t0 = time.perf_counter()
    if isinstance(cfg, GradientConfig):
        sol = gradient_plan(prob, cfg, generator=g)
        evals = (cfg.starts + 1) * cfg.steps * GRAD_EVALS_PER_STEP
        history = None
    else:
        sol = progressing(prob, cfg, generator=g)
        evals = sol.ga.evaluations // prob.n_scenarios
        if getattr(cfg, "polish", None) is not None:
            evals += cfg.polish.steps * GRAD_EVALS_PER_STEP
        history = sol.ga.history["best"].double()
    seconds = time.perf_counter() - t0
    # the continuous check, in float64 over every timeslot's segment (plans that converge onto the
    # 20 m boundary are judged without float32 rounding)
    ok = ~check_collisions(interpolate(prob.starts.double(), sol.finals.double()), prob.rule, continuous=True).violated
    return {
        "fitness": sol.score.fitness.double(),
        "feasible": ok,
        "seconds": seconds,
        "evals": evals,
        "history": history,
        "axis": None if history is None else eval_axis(cfg),
    }


def summarise(res: dict, ga: dict, best: torch.Tensor, n: int) -> dict:
    f = res["fitness"]
    return {
        "fitness_mean": float(f.mean()),
        "log10_fitness_mean": float(torch.log10(1 + f).mean()),
        "ratio_to_ga": float(f.mean() / ga["fitness"].mean()),
        "better_than_ga": float((f > ga["fitness"] * (1 + 1e-6)).double().mean()),
        "feasible": float(res["feasible"].double().mean()),
        "seconds_per_decision": res["seconds"] / n,
        "evals_per_scene": res["evals"],
        "evals_per_s": res["evals"] * n / res["seconds"],
        "gap_to_best_mean": float((f / best).mean()),
        "within_5pct_of_best": float((f >= 0.95 * best).double().mean()),
    }


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="20 scenes, standard preset, budget 2,500 only")
    ap.add_argument("--rules", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--presets", default="standard,released")
    ap.add_argument("--budgets", type=int, nargs="+", default=[2500, 25000])
    ap.add_argument("--exhaustive", type=int, default=0, help="discrete runs checked against the exact optimum")
    ap.add_argument("--figure", default=os.path.join(ROOT, "results", "planners.png"))
    ap.add_argument("--threads", default="auto", help="torch threads: auto (uavswarm.threads) or an int")
    args = ap.parse_args(argv)
    threads = set_threads(args.threads)
    starts, jam = load_paper_test_inputs(default_test_inputs_path())
    presets, budgets = args.presets.split(","), args.budgets
    if args.quick:
        starts, jam, presets, budgets = starts[:20], jam[:20], ["standard"], [2500]
    n = starts.shape[0]
    machine = f"{platform.machine()}, {os.cpu_count()} cores, torch {torch.__version__}, threads {threads}"
    print(f"uavswarm planners on {n} test scenes; machine: {machine}")
    print(
        f"{'preset':<9}{'rule':>5}{'budget':>8} {'planner':<15}{'mean F':>11}{'x GA':>8}{'> GA':>7}{'feas':>6}"
        f"{'s/dec':>9}{'evals/s':>11}{'gap':>6}{'<=5%':>6}"
    )
    out = {"machine": machine, "scenes": n, "rows": [], "curves": {}}
    for preset in presets:
        radio = RadioConfig.preset(preset)
        for rule in args.rules:
            prob = EpochProblem(starts, jam, rule, radio)
            results = {}
            for budget in budgets:
                for name, cfg in planners(budget, rule).items():
                    results[(budget, name)] = run_planner(prob, cfg)
                hy_s = results[(budget, "algo=cmaes" if (budget, "algo=cmaes") in results else "hybrid")]["seconds"]
                ga_s = results[(budget, "ga")]["seconds"]
                gens = max(1, round(planners(budget, rule)["ga"].generations * hy_s / ga_s))
                results[(budget, "ga_time")] = run_planner(prob, GAConfig(generations=gens))
            ex = exhaustive_discrete(prob)  # the exact optimum on the target grid: a plan of the continuous space too
            ok = ~check_collisions(
                interpolate(prob.starts.double(), ex.finals.double()), rule, continuous=True
            ).violated
            results[(plan_count(prob), "grid optimum")] = {
                "fitness": ex.score.fitness.double(),
                "feasible": ok,
                "seconds": ex.seconds,
                "evals": plan_count(prob),
                "history": None,
                "axis": None,
            }
            best = torch.stack([r["fitness"] for r in results.values()]).amax(0)
            for (budget, name), r in results.items():
                s = summarise(r, results.get((budget, "ga"), results[(budgets[0], "ga")]), best, n)
                out["rows"].append({"preset": preset, "rule": rule, "budget": budget, "planner": name, **s})
                print(
                    f"{preset:<9}{rule:>5}{budget:>8} {name:<15}{s['fitness_mean']:>11.3e}{s['ratio_to_ga']:>8.3g}"
                    f"{s['better_than_ga']:>7.2f}{s['feasible']:>6.2f}{s['seconds_per_decision']:>9.1e}"
                    f"{s['evals_per_s']:>11.3g}{s['gap_to_best_mean']:>6.2f}{s['within_5pct_of_best']:>6.2f}",
                    flush=True,
                )
                if r["history"] is not None and budget == max(budgets):
                    h = torch.log10(1 + r["history"]).mean(1)
                    panel = out["curves"].setdefault(f"{preset}, rule {rule}", {})
                    panel[name] = [r["axis"][: len(h)], h.tolist()]
    if args.exhaustive:
        out["discrete"] = discrete_check(args.exhaustive, args.rules)
    if args.figure and out["curves"]:
        _figure(out["curves"], args.figure)
        out["figure"] = args.figure
    print(json.dumps({k: v for k, v in out.items() if k != "curves"}))
    return out


def discrete_check(k: int, rules) -> dict:
    """GA, hybrid and the exhaustive search (the exact optimum, batched over the k runs) on k
    discrete runs (finals on the target grid), with each one's seconds per run."""
    starts, jam = discrete_runs()
    pick = torch.linspace(0, starts.shape[0] - 1, k).long()
    res = {}
    for rule in rules:
        prob = EpochProblem(starts[pick], jam[pick], rule)
        ex = exhaustive_discrete(prob)
        exact = ex.score.fitness.double()
        row = {"exhaustive_s_per_run": ex.seconds / k}
        for name, cfg in (("ga", GAConfig()), ("hybrid", hybrid(2500))):
            sol = progressing(prob, cfg, generator=torch.Generator().manual_seed(0), discrete=True)
            ratio = sol.score.fitness.double() / exact
            row[name] = {
                "mean_over_exact": float(sol.score.fitness.double().mean() / exact.mean()),
                "median_ratio": float(ratio.median()),
                "s_per_run": sol.seconds / k,
            }
        res[f"rule{rule}"] = row
        print(
            f"discrete grid, rule {rule}: GA {row['ga']['mean_over_exact']:.2f} of the exact optimum's mean "
            f"({row['ga']['s_per_run']:.4f} s per run), hybrid {row['hybrid']['mean_over_exact']:.2f} "
            f"({row['hybrid']['s_per_run']:.4f} s), exhaustive 1.00 ({row['exhaustive_s_per_run']:.4f} s per run)",
            flush=True,
        )
    return res


def _figure(curves: dict, path: str) -> None:
    """One panel per (preset, rule): mean log10(1 + best F) against evaluations, per planner."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from uavswarm.problems.plots import save

    panels = list(curves)
    cols = min(3, len(panels))
    rows = -(-len(panels) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols, 3.6 * rows), squeeze=False)
    names = list(dict.fromkeys(n for key in panels for n in curves[key]))  # every panel's planners, in order
    colour = {n: plt.get_cmap("tab10" if len(names) <= 10 else "tab20")(i) for i, n in enumerate(names)}
    for ax, key in zip(axes.flat, panels):
        for name, (x, y) in curves[key].items():  # a planner has one colour in every panel
            ax.plot(x, y, label=name, color=colour[name], ls="--" if name == "ga_time" else "-")
        ax.set_title(key)
        ax.set_xlabel("evaluations per scene")
        ax.set_ylabel("mean log10(1 + best F)")
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(panels) :]:
        ax.set_visible(False)
    handles = [plt.Line2D([], [], color=colour[n], ls="--" if n == "ga_time" else "-") for n in names]
    fig.legend(handles, names, loc="lower center", ncol=min(len(names), 9), fontsize=8)
    fig.suptitle("Planners on the authors' test scenes: quality against evaluations (the largest budget)")
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    save(fig, path)


if __name__ == "__main__":
    main()
