"""Rebuild what ships in assets/ for the default configuration (`python scripts/make_assets.py`).

- assets/datasets/: the small discrete GA data sets (every 28th of the 12,740 runs), the
  continuous GA test sets (the authors' 100 inputs), and the default teacher's discrete training
  sets, small and full (when that teacher is not the GA: the exhaustive search takes about 7
  minutes per rule here, the GA's full sets are made at run time in 40 s), rules 1-3;
- assets/ppo/ (with --ppo): the PPO policies `python train.py algo=ppo rule=R` trains, with their
  provenance (configuration fingerprint, command, seed) and reward history;
- `--ship FOLDER ...`: policies trained already (a world's PPO, MAPPO, IPPO: the folders
  `python train.py algo=... scenario=<world>` wrote under artifacts/ppo/), shipped the same way
  (policy, provenance, history), under the folder's own name, which is their configuration's key.

Everything is named after the fingerprint of the configuration that made it, so the files are
exactly those `python evaluate.py` looks for. Data sets are deterministic: a rebuild on the same
torch version gives the same files. PPO training takes a few minutes per rule on 2 CPU cores.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from uavswarm.learning import datasets as ds  # noqa: E402
from uavswarm.workflows import artifacts, prepare  # noqa: E402
from uavswarm.workflows.config import RunConfig  # noqa: E402


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rules", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--ppo", action="store_true", help="also train and ship the PPO policies")
    ap.add_argument("--no-datasets", action="store_true", help="keep the shipped data sets")
    ap.add_argument("--work", default=os.path.join(ROOT, "artifacts"), help="artifacts_dir for the full data sets")
    ap.add_argument("--ship", nargs="+", default=[], metavar="FOLDER", help="ship these trained policies and stop")
    a = ap.parse_args(argv)
    if a.ship:
        for src in a.ship:
            ship_policy(src)
        return
    out = os.path.join(artifacts.ASSETS, "datasets")
    os.makedirs(out, exist_ok=True)
    for rule in a.rules:
        run = RunConfig(rule=rule, artifacts_dir=a.work)
        prepare(run)
        specs = [
            artifacts.dataset_spec(run, rule, "discrete", small=True),
            artifacts.dataset_spec(run, rule, "continuous"),
        ]
        if run.teacher_for(rule) != "ga":
            specs += [artifacts.training_spec(run, rule, small=True), artifacts.training_spec(run, rule, small=False)]
        for spec in [] if a.no_datasets else specs:
            name = artifacts.dataset_name(spec)
            path = os.path.join(out, name)
            made = os.path.join(a.work, "datasets", name)  # made already (e.g. by evaluate.py): the same file
            if os.path.exists(path):
                os.remove(path)
            if os.path.exists(made) and ds._file_fingerprint(made) == spec.fingerprint():
                shutil.copy2(made, path)
            else:
                ds.generate(spec, path)
            print(f"wrote {path}")
        if a.ppo:
            from uavswarm.workflows.algorithms import ppo

            run = RunConfig(algo="ppo", rule=rule, artifacts_dir=a.work)
            res = ppo.train(run, os.path.join(a.work, "ppo_runs"), print)
            ship_policy(os.path.dirname(res["policy"]))


def ship_policy(src: str) -> str:
    """Copy a trained policy's folder (its policy, provenance and history) into assets/ppo/."""
    src = os.path.normpath(src)
    missing = [n for n in ("policy.pt", "provenance.json", "history.json") if not os.path.exists(os.path.join(src, n))]
    if missing:
        raise SystemExit(f"--ship {src}: not a trained policy's folder (missing {missing})")
    dest = os.path.join(artifacts.ASSETS, "ppo", os.path.basename(src))
    shutil.rmtree(dest, ignore_errors=True)
    os.makedirs(dest)
    for name in ("policy.pt", "provenance.json", "history.json"):
        shutil.copy2(os.path.join(src, name), os.path.join(dest, name))
    print(f"shipped {dest}")
    return dest


if __name__ == "__main__":
    main()
