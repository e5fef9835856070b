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
    assert "bit for bit" in proc.stdout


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
