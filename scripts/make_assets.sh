#!/usr/bin/env bash
# Regenerate the small GA data sets shipped under assets/ (for tests and the demo).
# Discrete: every 28th run of the 12,740 (455 runs x 24 orderings = 10,920 rows per rule);
# continuous: the authors' 100 test inputs (2,400 rows per rule). Released GA settings.
set -euo pipefail
cd "$(dirname "$0")/.."
PY="${PYTHON:-.venv/bin/python}"
rm -f assets/ga_discrete_small_rule*.npz assets/ga_continuous_rule*.npz
for rule in 1 2 3; do
  "$PY" -m uavswarm.datasets "assets/ga_discrete_small_rule${rule}.npz" --kind discrete --rule "$rule" --runs 0 12740 28 --chunk-runs 455
  "$PY" -m uavswarm.datasets "assets/ga_continuous_rule${rule}.npz" --kind continuous --rule "$rule" --chunk-runs 100
done
