"""Bit for bit against the outputs stored in tests/golden/ (scripts/golden.py): the paper's table (a
small evaluation: a row per algorithm under every rule), kernel values, environment observations,
behaviour cloning's rows and the paper's scenarios. The world's evaluation is part of the stored copy
too; ``python scripts/golden.py --check`` compares it as well (about 30 s more, before a
restructuring). A change that moves any of them on purpose stores a new reference with
``python scripts/golden.py --write`` and says why in its commit."""

import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_outputs_bit_for_bit():
    proc = subprocess.run(
        [sys.executable, os.path.join(ROOT, "scripts", "golden.py"), "--check", "--only", "paper", "api"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stdout[-6000:] + proc.stderr[-3000:]
    # bit for bit on the reference's machine; elsewhere (another CPU model) as far as it allows
    assert "bit for bit" in proc.stdout or "as far as another machine allows" in proc.stdout


def test_check_catches_a_moved_number(tmp_path):
    """The comparison itself: a stored copy with one value changed is reported."""
    sys.path.insert(0, os.path.join(ROOT, "scripts"))
    try:
        import golden
    finally:
        sys.path.pop(0)
    import numpy as np

    outputs = {"api/x": np.arange(4.0), "paper/comparison": "[]"}
    golden._save(outputs, str(tmp_path))
    assert golden.compare(outputs, str(tmp_path)) == []
    moved = {"api/x": np.arange(4.0) + np.array([0, 0, 1e-12, 0]), "paper/comparison": "[]"}
    assert [d.split(":")[0] for d in golden.compare(moved, str(tmp_path))] == ["api/x"]
    assert golden.compare({"api/x": np.arange(4.0)}, str(tmp_path)) == ["missing now: paper/comparison"]


def test_another_machine_is_checked_to_rounding_and_by_names(tmp_path):
    """On a machine other than the reference's, floats may move by rounding, iterative searches may
    take other paths (their arrays and table numbers are not compared), but names, integers and
    anything beyond rounding still fail."""
    sys.path.insert(0, os.path.join(ROOT, "scripts"))
    try:
        import golden
    finally:
        sys.path.pop(0)
    import json

    import numpy as np

    rows = [{"rule": "1", "algorithm": "ga", "n": "4", "fitness_mean": "1.0"}]
    stored = {
        "api/kernel/f": np.array([1.0, 2.0]),
        "api/scenario/f": np.array([5.0]),
        "api/env/done": np.array([True, False]),
        "paper/comparison": json.dumps(rows),
    }
    golden._save(stored, str(tmp_path))
    moved_rows = [dict(rows[0], fitness_mean="1.5")]
    rounding = {
        "api/kernel/f": np.array([1.0 + 1e-7, 2.0]),
        "api/scenario/f": np.array([9.0]),
        "api/env/done": np.array([True, False]),
        "paper/comparison": json.dumps(moved_rows),
    }
    assert golden.compare(rounding, str(tmp_path), exact=False) == []
    assert len(golden.compare(rounding, str(tmp_path), exact=True)) == 3
    wrong = dict(rounding, **{"api/kernel/f": np.array([1.1, 2.0]), "api/env/done": np.array([True, True])})
    assert [d.split(":")[0] for d in golden.compare(wrong, str(tmp_path), exact=False)] == [
        "api/env/done",
        "api/kernel/f",
    ]
    renamed = dict(rounding, **{"paper/comparison": json.dumps([dict(rows[0], algorithm="cmaes")])})
    assert [d.split(":")[0] for d in golden.compare(renamed, str(tmp_path), exact=False)] == ["paper/comparison"]
