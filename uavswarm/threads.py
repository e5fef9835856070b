"""uavswarm.threads: how many intra-op threads torch (and scikit-learn / XGBoost) may use.

Torch's OpenMP threads wait for each other at the end of every parallel operation. When several
processes share the cores (a ``hydra/launcher=local_parallel`` sweep, CI, a shared node) and each
runs as many threads as there are cores, those waits stall on descheduled threads and the
throughput collapses (measured: 1,691 env steps/s at 1,024 environments against 111,771 with one
thread per process; ``benchmarks/contention.py``). The policy here keeps the total number of
threads of all uavswarm processes on a machine at about the number of usable cores:

- ``set_threads(n)`` fixes n threads; ``set_threads("auto")`` (the default) takes the usable
  cores (CPU affinity, cgroup quota, ``SLURM_CPUS_PER_TASK``) divided by the number of live
  uavswarm processes on this machine that follow "auto" (each registers a small pid file in a
  per-user temporary folder) and by ``jobs`` (the parallel jobs a launcher runs), at least 1;
- ``rebalance()`` re-reads that count at most once a second; the environment's step, the GA's
  generation loop and the data-set chunk loop call it, so a process that started alone gives
  cores back when others start, and takes them again when they end;
- ``ensure()`` applies the default once, on first use of the library's heavy paths, unless the
  user chose already (``set_threads``, ``torch.set_num_threads`` or ``UAVSWARM_THREADS``;
  ``UAVSWARM_THREADS=off`` leaves torch alone);
- ``leave()`` and ``standing_aside()``: a process that only waits on its workers (``evaluate.py``'s
  ``eval.jobs``), or a worker between its tasks, is not counted meanwhile, so the busy ones share
  every core.

Results do not depend on the thread count except for the rounding of large reductions.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import tempfile
import time

import torch

__all__ = [
    "set_threads",
    "rebalance",
    "ensure",
    "current",
    "usable_cores",
    "parse_threads",
    "leave",
    "standing_aside",
]

_TORCH_DEFAULT = torch.get_num_threads()
_OMP_AT_IMPORT = os.environ.get("OMP_NUM_THREADS")  # a user's explicit choice
_STATE: dict = {"mode": None, "jobs": 1, "cap": None, "applied": None, "checked": 0.0, "pidfile": None}
_RECHECK_S = 1.0


def usable_cores() -> int:
    """Cores this process may run on: CPU affinity, capped by a cgroup quota and SLURM's allocation."""
    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        n = os.cpu_count() or 1
    try:
        with open("/sys/fs/cgroup/cpu.max") as f:
            quota, period = f.read().split()[:2]
        if quota != "max":
            n = min(n, max(1, int(int(quota) / int(period))))
    except (OSError, ValueError):
        pass
    slurm = os.environ.get("SLURM_CPUS_PER_TASK")
    if slurm and slurm.isdigit():
        n = min(n, int(slurm))
    return max(1, n)


def parse_threads(value) -> int | str:
    """``"auto"`` or an int >= 1 (also from a string); anything else raises, naming the value."""
    if isinstance(value, str) and value.strip().lower() == "auto":
        return "auto"
    if isinstance(value, str) and value.strip().isdigit():
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"threads must be 'auto' or an int >= 1, got {value!r}")
    return value


def _folder() -> str:
    uid = os.getuid() if hasattr(os, "getuid") else 0
    return os.path.join(tempfile.gettempdir(), f"uavswarm-threads-{uid}")


def _register() -> None:
    if _STATE["pidfile"] is not None:
        return
    folder = _folder()
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, str(os.getpid()))
    with open(path, "w") as f:
        f.write(str(os.getpid()))
    _STATE["pidfile"] = path
    atexit.register(_unregister)


def _unregister() -> None:
    path, _STATE["pidfile"] = _STATE["pidfile"], None
    if path is not None:
        try:
            os.remove(path)
        except OSError:
            pass


def _live_processes() -> int:
    """uavswarm processes on this machine under the "auto" policy (this one included)."""
    live = 0
    try:
        names = os.listdir(_folder())
    except OSError:
        return 1
    for name in names:
        if not name.isdigit():
            continue
        pid = int(name)
        try:
            os.kill(pid, 0)
            live += 1
        except ProcessLookupError:  # a process that died without cleaning up
            try:
                os.remove(os.path.join(_folder(), name))
            except OSError:
                pass
        except PermissionError:  # alive, another user's (cannot happen in a per-user folder)
            live += 1
    return max(1, live)


def _auto_threads() -> int:
    n = max(1, usable_cores() // max(1, _live_processes() * _STATE["jobs"]))
    return n if _STATE["cap"] is None else max(1, min(n, _STATE["cap"]))


def _apply(n: int) -> int:
    if _STATE["applied"] != n or torch.get_num_threads() != n:
        torch.set_num_threads(n)
        _STATE["applied"] = n
    # child processes (joblib workers, data loaders) start with the same share
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ[var] = str(n)
    return n


def set_threads(threads="auto", *, jobs: int = 1, cap: int | None = None) -> int:
    """Apply a thread policy to this process; returns the thread count now in force.

    ``threads``: an int >= 1, or ``"auto"`` (see the module docstring). ``jobs``: how many jobs a
    launcher runs at once on this machine (joblib's ``n_jobs``); ``cap``: an upper bound (a
    submitit job's ``cpus_per_task``). Both only shape "auto".
    """
    mode = parse_threads(threads)
    if not (isinstance(jobs, int) and jobs >= 1):
        raise ValueError(f"jobs must be an int >= 1, got {jobs!r}")
    if cap is not None and not (isinstance(cap, int) and cap >= 1):
        raise ValueError(f"cap must be an int >= 1 or None, got {cap!r}")
    _STATE.update(mode=mode, jobs=jobs, cap=cap, checked=time.monotonic())
    if mode == "auto":
        _register()
        return _apply(_auto_threads())
    _unregister()
    return _apply(mode)


def rebalance() -> int:
    """Under "auto", re-divide the cores among the live uavswarm processes (at most once a
    second; cheap to call from hot loops). Returns the thread count in force."""
    if _STATE["mode"] != "auto":
        return torch.get_num_threads()
    now = time.monotonic()
    if now - _STATE["checked"] < _RECHECK_S:
        return _STATE["applied"]
    _STATE["checked"] = now
    return _apply(_auto_threads())


def ensure() -> None:
    """Apply the default policy once, unless the user chose a thread count already."""
    if _STATE["mode"] is not None:
        rebalance()
        return
    env = os.environ.get("UAVSWARM_THREADS", "").strip()
    if env.lower() == "off":
        _STATE["mode"] = "off"
        return
    if env:
        set_threads(env)
    elif torch.get_num_threads() == _TORCH_DEFAULT and _OMP_AT_IMPORT is None:
        set_threads("auto")
    else:  # torch.set_num_threads was called, or OMP_NUM_THREADS set, by the user: theirs
        _STATE["mode"] = "user"


def leave() -> None:
    """This process stops counting among the live uavswarm processes (it only waits or idles now,
    as a worker between its tasks): the others rebalance to the cores it leaves. The next
    ``set_threads("auto")`` counts it again."""
    if _STATE["mode"] == "auto":
        _unregister()


@contextlib.contextmanager
def standing_aside():
    """While this process only waits on its uavswarm workers (``eval.jobs``), it leaves its share
    of the cores to them (:func:`leave`; a worker left alone takes them all); on leaving the
    block it counts again."""
    registered = _STATE["mode"] == "auto" and _STATE["pidfile"] is not None
    leave()
    try:
        yield
    finally:
        if registered:
            _register()
            _STATE["checked"] = 0.0  # its share is re-read at the next rebalance


def current() -> int:
    """Threads for work outside torch (scikit-learn's and XGBoost's n_jobs)."""
    return torch.get_num_threads()
