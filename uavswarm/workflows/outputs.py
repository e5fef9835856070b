"""An evaluation's output folder: one run's files only, each (rule, algorithm) unit kept as it
finishes, a log beside the tables, and a rerun that continues where an interrupted one stopped.

:class:`RunOutputs` is what ``evaluate.py`` (the paper's table and a world's) writes through:

- ``open`` checks that the folder can be written before any work, and clears the files an
  earlier run left there (its tables, samples, figures and log, listed in ``.run.json``, plus
  the names ``evaluate.py`` writes) unless the earlier run was this same configuration, did
  not finish, and ``resume`` is on: then its finished units are kept and reused;
- ``unit(rule, algo)`` returns a finished unit (its rows, samples, example trajectories and
  reference plans) or None; ``save_unit`` writes one atomically into ``.rows/`` and rewrites
  ``comparison.csv`` / ``.md`` with every row so far, so an interrupted run loses at most the
  unit it was computing;
- ``log`` tees every line into ``evaluate.log`` in the folder;
- each unit keeps its wall time (the data sets, models and policies it had to build included),
  and ``write_timing`` lists them in ``timing.csv``: where an evaluation's time goes.

The configuration is named by a fingerprint of everything the rows depend on (not the thread
count, the figures or where files go).
"""

from __future__ import annotations

import csv
import glob
import io
import json
import os
import pickle
from collections.abc import Callable

from uavswarm._io import atomic_json, atomic_write, check_writable

__all__ = ["RunOutputs", "OUTPUT_NAMES", "COLUMNS", "write_tables"]

#: the columns of comparison.csv and comparison.md, in order
COLUMNS = [
    "rule",
    "algorithm",
    "fitness_mean",
    "c_avg_mean",
    "c_min_mean",
    "collision_pct",
    "time_per_decision_s",
    "med_m",
    "fitness_median",
    "fitness_ci_low",
    "fitness_ci_high",
    "log10_fitness_mean",
    "fitness_feasible_mean",
    "best_known_ratio",
    "within_5pct_best",
    "n",
]

#: the files an evaluation writes into its folder (globs): cleared when another run starts there
#: (by name: other files there, such as the benchmarks' figures in results/, are left alone)
OUTPUT_NAMES = (
    "comparison.csv",
    "comparison.md",
    "samples.npz",
    "timing.csv",
    "evaluate.log",
    "radiation_pattern.png",
    "trajectories_rule*.png",
    "ga_fitness.png",
    "mission.png",
    "adaptive.png",
    "ppo_reward_rule*.png",
)
MANIFEST = ".run.json"
UNITS = ".rows"


class RunOutputs:
    """The output folder of one evaluation (see the module docstring)."""

    def __init__(self, out_dir: str, fingerprint: str, log: Callable = print):
        self.out_dir = out_dir
        self.fingerprint = fingerprint
        self._log = log
        self.rows: list[dict] = []
        self.files: set[str] = set()
        #: per unit visited, in order: rule, algorithm, wall_s (None: kept from a run that did not
        #: time it), kept (from an earlier run)
        self.timing: list[dict] = []
        #: the units this run's worker processes made (``eval.jobs``): read as kept, but not kept
        #: from an earlier run
        self.fresh: set[tuple[int, str]] = set()

    @classmethod
    def open(
        cls, out_dir: str, fingerprint: str, *, resume: bool = True, log: Callable = print, key: str = "out_dir"
    ) -> RunOutputs:
        check_writable(out_dir, key)
        out = cls(out_dir, fingerprint, log)
        old = out._manifest()
        # an interrupted run of this configuration is continued; a finished one is made anew
        same = old is not None and old.get("fingerprint") == fingerprint and not old.get("complete")
        keep = resume and same
        for pattern in OUTPUT_NAMES + tuple((old or {}).get("files", ())):
            if keep and pattern == "evaluate.log":  # a resumed run goes on with its log
                continue
            for path in glob.glob(os.path.join(out_dir, pattern)):
                if os.path.isfile(path):
                    os.remove(path)
        units = os.path.join(out_dir, UNITS)
        if not keep and os.path.isdir(units):
            for path in glob.glob(os.path.join(units, "*")):
                os.remove(path)
        atomic_json(os.path.join(out_dir, MANIFEST), {"fingerprint": fingerprint, "complete": False, "files": []})
        done = out.finished_units()
        if done:
            names = ", ".join(done[:6]) + (", ..." if len(done) > 6 else "")
            out.log(
                f"[eval] resuming the run in {out_dir}: {len(done)} finished (rule, algorithm) unit(s) kept "
                f"({names}); eval.resume=false starts over"
            )
        elif same and not resume:
            out.log(f"[eval] eval.resume=false: the earlier run in {out_dir} is cleared and started over")
        return out

    # -- the log ----------------------------------------------------------------------------------
    def log(self, msg: str) -> None:
        self._log(msg)
        with open(os.path.join(self.out_dir, "evaluate.log"), "a") as f:
            f.write(f"{msg}\n")
        self.files.add("evaluate.log")

    # -- units ------------------------------------------------------------------------------------
    def _unit_path(self, rule: int, algo: str) -> str:
        return os.path.join(self.out_dir, UNITS, f"rule{rule}_{algo}.pkl")

    def finished_units(self) -> list[str]:
        return sorted(os.path.basename(p)[:-4] for p in glob.glob(os.path.join(self.out_dir, UNITS, "*.pkl")))

    def has_unit(self, rule: int, algo: str) -> bool:
        """Whether (rule, algo) is finished in the folder (:meth:`unit` reads it; the folder, once
        opened, holds this configuration's units only)."""
        return os.path.exists(self._unit_path(rule, algo))

    def unit(self, rule: int, algo: str) -> dict | None:
        """A finished unit of this configuration (``rows``, ``samples``, ``examples``, ``extra``), or None.
        Its rows join :attr:`rows`, the table in the order the units are visited (as
        :meth:`save_unit`'s do)."""
        path = self._unit_path(rule, algo)
        if not os.path.exists(path):
            return None
        try:
            with open(path, "rb") as f:
                blob = pickle.load(f)
        except Exception as exc:  # noqa: BLE001 - an unreadable unit is computed again, and says so
            self.log(f"[eval] {path} is unreadable ({type(exc).__name__}): computing rule {rule} {algo} again")
            return None
        if not isinstance(blob, dict) or blob.get("fingerprint") != self.fingerprint:
            return None
        self.rows.extend(blob["rows"])
        blob["kept"] = (rule, algo) not in self.fresh
        self.timing.append({"rule": rule, "algorithm": algo, "wall_s": blob.get("wall_s"), "kept": blob["kept"]})
        return blob

    def save_unit(
        self,
        rule: int,
        algo: str,
        rows: list[dict],
        samples: dict,
        examples: dict | None = None,
        extra=None,
        wall_s: float | None = None,
    ) -> None:
        """Keep a finished unit (atomically), then rewrite the tables with every row so far.
        ``wall_s``: the unit's wall time, what it built included (``timing.csv``)."""
        blob = {
            "fingerprint": self.fingerprint,
            "rule": rule,
            "algo": algo,
            "rows": rows,
            "samples": samples,
            "examples": examples or {},
            "extra": extra,
            "wall_s": wall_s,
        }
        atomic_write(self._unit_path(rule, algo), lambda f: pickle.dump(blob, f), suffix=".pkl")
        self.rows.extend(rows)
        self.timing.append({"rule": rule, "algorithm": algo, "wall_s": wall_s, "kept": False})
        if self.rows:
            write_tables(self.rows, self.out_dir)
            self.files.update(("comparison.csv", "comparison.md"))

    def write_timing(self) -> str:
        """``timing.csv``: each unit's wall time in the order visited (rule, algorithm, wall_s,
        kept), then the total of those timed. Returns its path."""
        path = os.path.join(self.out_dir, "timing.csv")
        timed = [t["wall_s"] for t in self.timing if t["wall_s"] is not None]

        def write(f):
            w = csv.writer(f, lineterminator="\n")
            w.writerow(["rule", "algorithm", "wall_s", "kept"])
            for t in self.timing:
                w.writerow([t["rule"], t["algorithm"], "" if t["wall_s"] is None else f"{t['wall_s']:.2f}", t["kept"]])
            w.writerow(["", "total", f"{sum(timed):.2f}", ""])

        atomic_write(path, write, binary=False, suffix=".csv")
        self.files.add("timing.csv")
        return path

    # -- the end ----------------------------------------------------------------------------------
    def wrote(self, *paths: str) -> None:
        """Files of this run (paths in the folder), cleared when another run starts there."""
        for p in paths:
            self.files.add(os.path.relpath(p, self.out_dir))

    def finish(self) -> None:
        atomic_json(
            os.path.join(self.out_dir, MANIFEST),
            {"fingerprint": self.fingerprint, "complete": True, "files": sorted(self.files)},
        )

    def _manifest(self) -> dict | None:
        try:
            with open(os.path.join(self.out_dir, MANIFEST)) as f:
                return json.load(f)
        except (OSError, ValueError):
            return None


def write_tables(rows: list[dict], out_dir: str) -> None:
    """``comparison.csv`` and ``comparison.md``, atomically; an empty table is refused."""
    if not rows:
        raise ValueError(f"no rows to write: the comparison in {out_dir!r} is left as it was")

    def write_csv(f):
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)

    buf = io.StringIO()
    write_csv(buf)
    atomic_write(os.path.join(out_dir, "comparison.csv"), lambda f: f.write(buf.getvalue()), binary=False)

    def fmt(v):
        if isinstance(v, float):
            return "nan" if v != v else (f"{v:.3g}" if abs(v) < 1e4 and abs(v) >= 1e-2 or v == 0 else f"{v:.2e}")
        return str(v)

    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(fmt(r[c]) for c in COLUMNS) + " |" for r in rows]
    atomic_write(os.path.join(out_dir, "comparison.md"), lambda f: f.write("\n".join(lines) + "\n"), binary=False)
