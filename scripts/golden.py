"""Outputs that a restructuring must keep bit for bit, against a stored copy.

    python scripts/golden.py --check          # compare with tests/golden/ (exit 1 on a difference)
    python scripts/golden.py --write          # store the current outputs as the reference

What is compared:

- ``paper``: ``python evaluate.py eval.max_inputs=4 eval.quick=true eval.figures=false
  eval.heldout=[beyond]`` from empty folders: every row of ``comparison.csv`` (and of the held-out
  set's, ``heldout/beyond/``) but its timing column, every array of ``samples.npz``,
  the run's rows fingerprint and the names (fingerprints) of the artefacts it built. The shipped PPO
  policies of ``assets/`` load under their keys, or the run would train stand-ins and differ.
- ``world``: the same for ``python evaluate.py scenario=swarm8_patrol scenario.scenes=6``.
- ``api``: kernel values (every antenna, both link modes, float32 and float64), the environment's
  observations and rewards (epoch and closed loop, the paper and a world), and small runs of the
  paper's scenarios (static antennas, static formation, mission, adaptive).

A reference is written once, before a change that must not move any number; ``--check`` after it.
The reference is made and checked with pinned numerical paths (``PINS``: AVX2 kernels, one thread)
and records its machine (``machine.json``): on the same CPU model and libraries the check is bit for
bit; on another it compares names, integers and non-iterative numbers to float rounding (the GA's
and CMA-ES's searches turn on every last bit, and an AVX-512 and an AVX2 machine round differently).
"""

from __future__ import annotations

import os

#: the numerical code paths the reference is made and checked with: torch's AVX2 kernels (not AVX-512,
#: which some machines have and others not), MKL and OpenBLAS likewise, one thread. Set before torch
#: is imported; the evaluations' processes inherit them.
PINS = {
    "ATEN_CPU_CAPABILITY": "avx2",
    "MKL_ENABLE_INSTRUCTIONS": "AVX2",
    "OPENBLAS_CORETYPE": "Haswell",
    "OMP_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
}
if __name__ == "__main__":  # the script's own process (and its children); importing it changes nothing
    os.environ.update(PINS)

import argparse  # noqa: E402
import csv  # noqa: E402
import glob  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402

import numpy as np  # noqa: E402
import torch  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
GOLDEN = os.path.join(ROOT, "tests", "golden")
#: columns that are measured, not computed
TIMING_COLUMNS = ("time_per_decision_s",)
EVAL_RUNS = {
    "paper": ["eval.max_inputs=4", "eval.quick=true", "eval.figures=false", "eval.heldout=[beyond]", "threads=1"],
    "world": ["scenario=swarm8_patrol", "scenario.scenes=6", "eval.figures=false", "threads=1"],
}


def _evaluate(name: str, overrides: list[str], work: str) -> dict[str, np.ndarray | str]:
    """Run evaluate.py into fresh folders; return its comparable outputs as named arrays/strings."""
    out, art = os.path.join(work, name, "out"), os.path.join(work, name, "art")
    # no best-known table: its gap columns move whenever assets/best_known.csv gains a plan
    # (tests/test_best_known.py checks them), which is no change of the code's outputs
    none = os.path.join(work, "no_best_known.csv")
    env = dict(os.environ, WANDB_MODE="disabled", PYTHONHASHSEED="0", UAVSWARM_BEST_KNOWN=none)
    cmd = [
        sys.executable,
        os.path.join(ROOT, "evaluate.py"),
        *overrides,
        f"out_dir={out}",
        f"artifacts_dir={art}",
        f"hydra.run.dir={os.path.join(work, name, 'hydra')}",
    ]
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {proc.returncode}:\n{proc.stderr[-3000:]}")
    table_dir = out if name == "paper" else os.path.join(out, "worlds", "swarm8_patrol")
    result: dict[str, np.ndarray | str] = {}
    tables = {"": table_dir}
    if name == "paper":  # and the held-out sets' tables (eval.heldout)
        for held in sorted(glob.glob(os.path.join(out, "heldout", "*", "comparison.csv"))):
            tables[f"heldout/{os.path.basename(os.path.dirname(held))}/"] = os.path.dirname(held)
    for prefix, folder in tables.items():
        with open(os.path.join(folder, "comparison.csv"), newline="") as f:
            rows = list(csv.DictReader(f))
        for row in rows:
            for key in TIMING_COLUMNS:
                row.pop(key, None)
        result[f"{prefix}comparison"] = json.dumps(rows, indent=0)
        with np.load(os.path.join(folder, "samples.npz")) as z:
            for key in z.files:
                result[f"{prefix}samples/{key}"] = z[key]
        with open(os.path.join(folder, ".run.json")) as f:
            result[f"{prefix}rows_fingerprint"] = json.load(f)["fingerprint"]
    built = sorted(
        os.path.relpath(os.path.join(d, f), art) for d, _, fs in os.walk(art) for f in fs if ".locks" not in d
    )
    result["artefacts"] = "\n".join(built)
    return result


def _api() -> dict[str, np.ndarray | str]:
    """Kernel values, environment observations and the paper's scenarios, through the Python API."""
    from uavswarm.learning.env import EnvConfig, SwarmEnvCore
    from uavswarm.physics.radio import LINK_MODES, RadioConfig, link_metrics
    from uavswarm.planners.ga import GAConfig
    from uavswarm.planners.scenarios import adaptive, mission, static_antenna, static_formation
    from uavswarm.problems.worlds import WorldConfig

    torch.set_num_threads(1)
    out: dict[str, np.ndarray | str] = {}
    g = torch.Generator().manual_seed(7)
    pos = torch.rand(32, 4, 2, generator=g, dtype=torch.float64) * 120.0
    nulls = torch.rand(32, 4, generator=g, dtype=torch.float64) * 360.0 - 180.0
    jam = torch.rand(32, 2, generator=g, dtype=torch.float64) * torch.tensor([120.0, 600.0], dtype=torch.float64)
    import dataclasses

    from uavswarm.physics.antenna import pattern_from_dict

    antennas = {
        "null_steering": {},
        "omni": {},
        "two_element": {},
        "ula4": {"pattern": "array", "layout": "ula", "elements": 4},
        "uca6": {"pattern": "array", "layout": "uca", "elements": 6},
    }
    for preset in ("standard", "released"):
        for ant, params in antennas.items():
            pattern = pattern_from_dict({"pattern": ant, **params} if not params else params)
            radio = dataclasses.replace(RadioConfig.preset(preset), uav_antenna=pattern)
            for links in LINK_MODES:
                for dtype in (torch.float32, torch.float64):
                    angles = "strongest" if "pattern" in params else nulls.to(dtype)  # an array steers itself
                    m = link_metrics(pos.to(dtype), angles, jam.to(dtype), radio, links)
                    key = f"kernel/{preset}/{ant}/{links}/{str(dtype)[6:]}"
                    out[f"{key}/c_avg"] = m.c_avg.numpy()
                    out[f"{key}/c_min"] = m.c_min.numpy()
                    out[f"{key}/fitness"] = m.fitness.numpy()
    two = ((0.0, 170.0, 500.0, 500.0), (0.0, 170.0, -420.0, -420.0))
    patrol = {"model": "patrol", "speed_mps": 5.0}
    reactive = {"model": "reactive", "speed_mps": 20.0}
    walk = {"model": "random_walk", "sigma_mps": 10.0}
    envs = {
        "paper_epoch": EnvConfig(num_envs=16, mode="epoch", rule=2, seed=3),
        "paper_timeslot": EnvConfig(num_envs=16, mode="timeslot", rule=1, seed=3),
        "paper_timeslot_nulls": EnvConfig(
            num_envs=8, mode="timeslot", rule=3, seed=4, control_nulls=True, epochs_per_episode=2
        ),
        "paper_fixed": EnvConfig(num_envs=4, mode="epoch", rule=1, seed=3, random_starts=False, random_jammer=False),
        "paper_safety": EnvConfig(num_envs=16, mode="epoch", rule=3, safety_layer=True, seed=3),
        "world_epoch": EnvConfig(
            num_envs=8, mode="epoch", rule=2, seed=3, world=WorldConfig(n_uavs=8, jammers=two, motion=patrol)
        ),
        "world_bearing": EnvConfig(
            num_envs=8, mode="epoch", rule=1, seed=3, jammer_obs="bearing", world=WorldConfig(n_uavs=8, jammers=two)
        ),
        "world_3d": EnvConfig(
            num_envs=8,
            mode="epoch",
            rule=3,
            seed=3,
            safety_layer=True,
            world=WorldConfig(n_uavs=6, altitude_m=(20.0, 60.0)),
        ),
        "world_timeslot": EnvConfig(
            num_envs=8,
            mode="timeslot",
            rule=2,
            seed=3,
            epochs_per_episode=2,
            world=WorldConfig(n_uavs=6, jammers=two, motion=patrol),
        ),
        "world_timeslot_reactive": EnvConfig(
            num_envs=8, mode="timeslot", rule=3, seed=5, world=WorldConfig(n_uavs=5, motion=reactive)
        ),
        "world_timeslot_walk_3d": EnvConfig(
            num_envs=6,
            mode="timeslot",
            rule=1,
            seed=5,
            jammer_obs="bearing",
            world=WorldConfig(n_uavs=4, motion=walk, altitude_m=(20.0, 60.0)),
        ),
    }
    for name, cfg in envs.items():
        core = SwarmEnvCore(cfg)
        core.reset()
        out[f"env/{name}/obs_dims"] = np.array([core.obs_dims["policy"], core.obs_dims["critic"]])
        ga = torch.Generator().manual_seed(11)
        for step in range(7):
            for k, v in core.observations().items():
                out[f"env/{name}/{step}/obs/{k}"] = v.numpy()
            act = torch.rand(cfg.num_envs, core.num_actions, generator=ga) * 2 - 1
            reward, terminated, truncated, info = core.step(act)
            out[f"env/{name}/{step}/reward"] = reward.numpy()
            out[f"env/{name}/{step}/done"] = (terminated | truncated).numpy()
            for k in ("fitness", "violation"):
                out[f"env/{name}/{step}/{k}"] = info[k].numpy()
            core.reset(torch.nonzero(terminated | truncated).flatten())
    out.update(_cloning(envs))
    small = GAConfig(population=12, generations=4)
    g = torch.Generator().manual_seed(5)
    starts = torch.tensor([[[5.0, 5.0], [5.0, 55.0], [55.0, 5.0], [55.0, 55.0]]] * 2)
    jam2 = torch.tensor([[60.0, 500.0], [20.0, 300.0]])
    sa = static_antenna(starts, jam2, cfg=small, generator=g)
    out["scenario/static_antenna/fitness"] = sa.fitness.numpy()
    sf = static_formation(jam2, cfg=small, generator=g, rule=2)
    out["scenario/static_formation/fitness"] = sf.fitness.numpy()
    ms = mission(starts, jam2, 200.0, rule=2, cfg=small, generator=g, max_epochs=4)
    out["scenario/mission/trajectory"] = ms.trajectory.numpy()
    ad = adaptive(
        starts, jam2, torch.tensor([[300.0, 100.0], [-100.0, 200.0]]), rule=1, cfg=small, generator=g, max_epochs=4
    )
    out["scenario/adaptive/trajectory"] = ad.trajectory.numpy()
    return out


def _cloning(envs) -> dict[str, np.ndarray]:
    """Behaviour cloning's rows: from the shipped small GA data set (the paper's environment) and
    from small planner-taught data sets of drawn scenes (the paper's world, a world; epoch mode
    and the closed loop)."""
    import dataclasses

    from uavswarm.learning import datasets, rl
    from uavswarm.learning.env import SwarmEnvCore
    from uavswarm.learning.world_datasets import world_dataset
    from uavswarm.planners.ga import GAConfig
    from uavswarm.problems.worlds import WorldConfig
    from uavswarm.workflows.artifacts import shipped_dataset

    out: dict[str, np.ndarray] = {}
    data = datasets.load(shipped_dataset("discrete", 2, small=True)).subset(np.arange(0, 10920, 997))
    obs, act = rl.bc_targets(data, SwarmEnvCore(envs["paper_epoch"]), max_rows=8, seed=1)
    out["bc/paper/policy"], out["bc/paper/actions"] = obs["policy"].numpy(), act.numpy()
    tiny = GAConfig(population=8, generations=2)
    cases = {
        "paper_world": (WorldConfig.paper(), envs["paper_epoch"]),
        "world_epoch": (envs["world_epoch"].world, envs["world_epoch"]),
        "world_timeslot": (
            envs["world_timeslot"].world,
            dataclasses.replace(envs["world_timeslot"], epochs_per_episode=1),
        ),
    }
    for name, (world, cfg) in cases.items():
        wd = world_dataset(
            world, cfg.rule, tiny, rows=3, radio=cfg.radio, geometry=cfg.geometry, seed=2, progress=False
        )
        out[f"bc/{name}/features"] = wd.features
        out[f"bc/{name}/targets"] = wd.targets
        obs, act = rl.bc_targets(wd, SwarmEnvCore(dataclasses.replace(cfg, num_envs=4)), max_rows=40, seed=1)
        out[f"bc/{name}/policy"], out[f"bc/{name}/critic"] = obs["policy"].numpy(), obs["critic"].numpy()
        out[f"bc/{name}/actions"] = act.numpy()
    return out


def collect(only=None) -> dict[str, np.ndarray | str]:
    outputs: dict[str, np.ndarray | str] = {}
    with tempfile.TemporaryDirectory(prefix="uavswarm-golden-") as work:
        for name, overrides in EVAL_RUNS.items():
            if only is None or name in only:
                outputs.update({f"{name}/{k}": v for k, v in _evaluate(name, overrides, work).items()})
    if only is None or "api" in only:
        outputs.update({f"api/{k}": v for k, v in _api().items()})
    return outputs


def machine() -> dict:
    """What the numbers depend on beyond the code: the CPU, its instruction set and the libraries."""
    cpu = platform.processor()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return {
        "arch": platform.machine(),
        "cpu": cpu,
        "capability": torch.backends.cpu.get_cpu_capability(),
        "torch": torch.__version__,
        "numpy": np.__version__,
    }


#: on another machine, outputs of iterative searches (a GA's evolution turns on every last bit) are
#: not compared; the kernel's values, observations and cloning rows are, to float rounding
CHAOTIC = (
    "paper/samples/",
    "paper/heldout/",
    "world/samples/",
    "api/scenario/",
    "api/bc/paper_world/",
    "api/bc/world_epoch/",
    "api/bc/world_timeslot/",
)


def _save(outputs, path):
    arrays = {k: v for k, v in outputs.items() if not isinstance(v, str)}
    texts = {k: v for k, v in outputs.items() if isinstance(v, str)}
    os.makedirs(path, exist_ok=True)
    np.savez_compressed(os.path.join(path, "arrays.npz"), **arrays)
    with open(os.path.join(path, "texts.json"), "w") as f:
        json.dump(texts, f, indent=1, sort_keys=True)
    with open(os.path.join(path, "machine.json"), "w") as f:
        json.dump(machine(), f, indent=1, sort_keys=True)


def same_machine(path) -> bool:
    """Whether this machine is the one the reference was stored on (CPU model and libraries)."""
    try:
        with open(os.path.join(path, "machine.json")) as f:
            return json.load(f) == machine()
    except OSError:
        return False


def _rows_skeleton(text: str) -> str:
    """A table's rows without their numbers (rule, algorithm, n): what another machine must match."""
    return json.dumps([{k: r[k] for k in ("rule", "algorithm", "n")} for r in json.loads(text)])


def compare(outputs, path, only=None, exact: bool = True) -> list[str]:
    """The differences between ``outputs`` and the stored copy in ``path`` (empty: bit for bit).
    ``exact=False`` (another machine): texts, names and integer arrays still exactly; float arrays to
    rtol 1e-4 except those of iterative searches (``CHAOTIC``), tables by their rows' names only."""
    with open(os.path.join(path, "texts.json")) as f:
        texts = json.load(f)
    with np.load(os.path.join(path, "arrays.npz")) as z:
        stored = {**{k: z[k] for k in z.files}, **texts}
    if only is not None:
        stored = {k: v for k, v in stored.items() if k.split("/", 1)[0] in only}
    diffs = [f"missing now: {k}" for k in sorted(set(stored) - set(outputs))]
    diffs += [f"new, not stored: {k}" for k in sorted(set(outputs) - set(stored))]
    for k in sorted(set(stored) & set(outputs)):
        a, b = stored[k], outputs[k]
        if isinstance(a, str) or isinstance(b, str):
            if not exact and k.endswith("/comparison") and isinstance(a, str) and isinstance(b, str):
                a, b = _rows_skeleton(a), _rows_skeleton(b)
            if a != b:
                diffs.append(f"{k}: differs\n  stored: {str(a)[:300]}\n  now:    {str(b)[:300]}")
        elif a.dtype != b.dtype or a.shape != b.shape:
            diffs.append(f"{k}: differs (stored {a.dtype}{list(a.shape)}, now {b.dtype}{list(b.shape)})")
        elif exact or not np.issubdtype(a.dtype, np.floating):
            if not np.array_equal(a, b, equal_nan=True):
                diffs.append(f"{k}: differs (stored {a.dtype}{list(a.shape)}, now {b.dtype}{list(b.shape)})")
        elif not k.startswith(CHAOTIC) and not np.allclose(a, b, rtol=1e-4, atol=0.0, equal_nan=True):
            diffs.append(f"{k}: differs beyond float rounding (stored {a.dtype}{list(a.shape)})")
    return diffs


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    mode = p.add_mutually_exclusive_group(required=True)
    mode.add_argument("--check", action="store_true", help="compare with the stored copy")
    mode.add_argument("--write", action="store_true", help="store the current outputs as the reference")
    p.add_argument("--only", nargs="+", choices=[*EVAL_RUNS, "api"], help="a part of the outputs")
    p.add_argument("--dir", default=GOLDEN, help=f"where the reference lives (default {GOLDEN})")
    args = p.parse_args(argv)
    if args.write and args.only:
        p.error("--write stores the whole reference; --only is for --check")
    outputs = collect(args.only)
    if args.write:
        _save(outputs, args.dir)
        print(f"stored {len(outputs)} outputs in {args.dir}")
        return 0
    exact = same_machine(args.dir)
    if not exact:
        print(f"this machine ({machine()}) is not the reference's: numbers to float rounding, searches by names only")
    diffs = compare(outputs, args.dir, args.only, exact=exact)
    for d in diffs:
        print(d)
    verdict = ("bit for bit" if exact else "as far as another machine allows") if not diffs else f"{len(diffs)} differ"
    print(f"{len(outputs)} outputs compared: {verdict}")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
