"""Atomic file writes: a file is written under a temporary name beside it, then renamed, so a
reader never sees half of it and an interrupted write leaves the old file (or none)."""

from __future__ import annotations

import os
import tempfile
from typing import Callable, IO


def _umask_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write(path: str, write: Callable[[IO], None], *, binary: bool = True, suffix: str = "") -> str:
    """Call ``write(file)`` on a temporary file beside ``path``, then rename it to ``path``."""
    d = os.path.dirname(os.path.abspath(path))
    os.makedirs(d, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=d, prefix=".tmp-", suffix=suffix)
    try:
        with os.fdopen(fd, "wb" if binary else "w") as f:
            write(f)
        os.chmod(tmp, _umask_mode())  # mkstemp creates 0600; these are ordinary files
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
    return path
