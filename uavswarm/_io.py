"""Atomic file writes: a file is written under a temporary name beside it, then renamed, so a
reader never sees half of it and an interrupted write leaves the old file (or none)."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from typing import IO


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


def atomic_json(path: str, obj, *, indent: int | None = 1) -> str:
    """Write ``obj`` as JSON atomically (values json cannot encode are written with ``str``)."""
    import json

    return atomic_write(path, lambda f: json.dump(obj, f, indent=indent, default=str), binary=False, suffix=".json")


def atomic_torch_save(path: str, obj) -> str:
    import torch

    return atomic_write(path, lambda f: torch.save(obj, f), suffix=".pt")


class ArtifactError(ValueError):
    """An artefact file is unreadable (truncated, garbage) or was made under another configuration."""


def read_artifact(path: str, what: str, loader: Callable[[str], object]):
    """``loader(path)``, with a missing file and every way an unreadable file fails (a truncated
    zip or pickle, garbage bytes) reported as one error that names the file and what it was."""
    import os
    import pickle
    import zipfile

    if not os.path.exists(path):
        raise FileNotFoundError(f"{what} not found: {path!r}")
    try:
        return loader(path)
    except (
        EOFError,
        pickle.UnpicklingError,
        zipfile.BadZipFile,
        UnicodeDecodeError,
        OSError,
        KeyError,
        IndexError,
        RuntimeError,
        ValueError,
        TypeError,
        AttributeError,
        ImportError,
    ) as exc:
        if isinstance(exc, ArtifactError):
            raise
        raise ArtifactError(
            f"{what} {path!r} is unreadable ({type(exc).__name__}: {str(exc)[:200]}); delete it to have it made again"
        ) from exc


def check_writable(path: str, key: str) -> str:
    """Make the folder ``path`` and prove a file can be written there; otherwise raise
    PermissionError naming the setting ``key`` (before any work is done that would be lost)."""
    try:
        os.makedirs(path, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path, prefix=".write-check-")
        os.close(fd)
        os.remove(tmp)
    except OSError as exc:
        raise PermissionError(
            f"{key}: cannot write into {path!r} ({type(exc).__name__}: {exc.strerror or exc}); "
            f"choose a writable folder ({key}=...)"
        ) from None
    return path


def found_or_built(lock_dir: str, name: str, what: str, log: Callable, find: Callable, build: Callable):
    """``find()`` (None: not there), else ``build()`` under :class:`build_lock`, after one more
    ``find()`` with the lock held: another process may have built the artefact while this one
    waited for it."""
    found = find()
    if found is not None:
        return found
    with build_lock(lock_dir, name, what, log):
        found = find()  # built by another process while this one waited
        return build() if found is None else found


class build_lock:
    """``with build_lock(lock_dir, name, what, log):`` one process at a time builds the artefact
    ``name``: an exclusive ``flock`` on ``<lock_dir>/<name>.lock`` (released by the kernel when a
    holder dies). A process that finds it held says so, waits, and then goes on: the caller looks
    for the artefact again and uses what the other process made."""

    def __init__(self, lock_dir: str, name: str, what: str, log: Callable = print):
        self.path = os.path.join(lock_dir, name + ".lock")
        self.what, self.log, self.fd = what, log, None

    def __enter__(self):
        import fcntl
        import time

        os.makedirs(os.path.dirname(self.path), exist_ok=True)
        self.fd = os.open(self.path, os.O_CREAT | os.O_RDWR, _umask_mode())
        try:
            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            t0 = time.monotonic()
            self.log(f"[lock] another process is building {self.what}: waiting for it ({self.path})")
            fcntl.flock(self.fd, fcntl.LOCK_EX)
            self.log(f"[lock] {self.what}: the other process finished after {time.monotonic() - t0:.0f} s")
        return self

    def __exit__(self, *exc):
        import fcntl

        fcntl.flock(self.fd, fcntl.LOCK_UN)
        os.close(self.fd)
        return False
