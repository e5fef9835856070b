"""uavswarm.learning.chunks: the one resumable, shardable chunk runner behind every data set.

A data set is made in chunks, each kept as its own file in ``<out>.parts/`` as soon as it is solved,
so an interrupted run (SIGINT, SIGKILL, a lost node) loses at most the chunk it was solving:

- ``spec.json`` in the folder names the fingerprint of what is being made; a folder of another
  fingerprint is refused by name;
- every chunk file carries its index and that fingerprint, and on resume a file that is not what
  its name says (a copy, another job's chunk, a truncated or garbage file, missing arrays, the
  wrong row count) is named and solved again;
- with ``num_shards = k``, shard i solves chunks i, i + k, ...; whichever call finds every chunk
  present takes the merge lock and merges (a lock left by a dead process is taken over).

The GA data sets (:func:`uavswarm.learning.datasets.generate`) and the world data sets
(:func:`uavswarm.learning.world_datasets.world_dataset`) both run through :class:`ChunkRun`.
"""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Callable

import numpy as np

from uavswarm._io import atomic_write

__all__ = ["ChunkRun"]


class ChunkRun:
    """The chunks of one job in ``parts`` (see the module docstring): ``fingerprint`` names the job,
    ``describe`` is stored beside it (a JSON-able dict), chunk i holds ``rows(i)`` rows of the arrays
    ``keys``; ``what`` names the job in messages ("data set")."""

    def __init__(
        self,
        parts: str,
        fingerprint: str,
        n_chunks: int,
        rows: Callable[[int], int],
        keys: tuple[str, ...],
        describe: dict,
        what: str = "data set",
        chunk_name: str = "chunk",
    ):
        self.parts, self.fingerprint, self.n_chunks = parts, fingerprint, n_chunks
        self.rows, self.keys, self.describe, self.what, self.chunk_name = rows, keys, describe, what, chunk_name

    @property
    def _kind(self) -> str:  # "data-set spec"
        return self.what.replace(" ", "-")

    # -- the folder ------------------------------------------------------------------------------
    def path(self, i: int) -> str:
        return os.path.join(self.parts, f"{self.chunk_name}_{i:05d}.npz")

    def open(self) -> None:
        """Make the folder, or check that it is this job's (``spec.json``); another's raises ``ValueError``."""
        os.makedirs(self.parts, exist_ok=True)
        spec_file = os.path.join(self.parts, "spec.json")
        if os.path.exists(spec_file):
            with open(spec_file) as f:
                old = json.load(f)
            if old.get("fingerprint") != self.fingerprint:
                raise ValueError(
                    f"{self.parts} holds chunks of another {self._kind} spec (fingerprint {old.get('fingerprint')}, "
                    f"this spec {self.fingerprint}); use another output path or delete that folder"
                )
        else:
            text = json.dumps({"fingerprint": self.fingerprint, "spec": self.describe}, indent=1)
            atomic_write(spec_file, lambda f: f.write(text), binary=False)

    def problem(self, i: int) -> str | None:
        """Why the file of chunk ``i`` cannot be used as chunk ``i`` of this job (None: it can)."""
        try:
            with np.load(self.path(i), allow_pickle=False) as z:
                if "chunk_index" not in z.files or "spec_fingerprint" not in z.files:
                    return "it carries no chunk index or spec fingerprint"
                if int(z["chunk_index"]) != i:
                    return f"it holds chunk {int(z['chunk_index'])}, not chunk {i}"
                if str(z["spec_fingerprint"]) != self.fingerprint:
                    return f"it belongs to {self._kind} spec {str(z['spec_fingerprint'])}, not {self.fingerprint}"
                missing = [k for k in self.keys if k not in z.files]
                if missing:
                    return f"it lacks {missing}"
                short = [k for k in self.keys if z[k].shape[0] != self.rows(i)]
                if short:
                    return f"{short} hold {z[short[0]].shape[0]} runs, not {self.rows(i)}"
        except Exception as exc:  # noqa: BLE001 - any unreadable file is reported by name
            return f"it is unreadable ({type(exc).__name__}: {str(exc)[:120]})"
        return None

    def done(self, i: int) -> bool:
        return os.path.exists(self.path(i))

    def complete(self) -> bool:
        return all(self.done(i) for i in range(self.n_chunks))

    # -- running ---------------------------------------------------------------------------------
    def run(
        self,
        solve: Callable[[int], dict],
        *,
        shard: int | None = None,
        num_shards: int = 1,
        max_chunks: int | None = None,
        progress=None,
    ) -> int:
        """Solve this shard's chunks that are not done yet (``solve(i)`` -> the chunk's arrays),
        each written atomically with its index and the fingerprint as soon as it is solved; chunks
        found already there are trusted only when they prove to be this job's chunk i. ``progress``:
        an object with ``update(rows)`` (a tqdm bar). Returns how many chunks were solved now."""
        mine = [i for i in range(self.n_chunks) if shard is None or i % num_shards == shard]
        for i in mine:
            why = self.problem(i) if self.done(i) else None
            if why is not None:
                print(
                    f"[data] {self.path(i)} is not chunk {i} of this {self.what} ({why}): solving it again",
                    file=sys.stderr,
                )
                os.remove(self.path(i))
        todo = [i for i in mine if not self.done(i)]
        if progress is not None:
            progress.update(sum(self.rows(i) for i in mine if i not in todo))
        solved = 0
        for i in todo:
            if max_chunks is not None and solved >= max_chunks:
                break
            arrays = dict(solve(i), chunk_index=np.int64(i), spec_fingerprint=np.array(self.fingerprint))
            atomic_write(self.path(i), lambda f, a=arrays: np.savez_compressed(f, **a), suffix=".npz")
            solved += 1
            if progress is not None:
                progress.update(self.rows(i))
        return solved

    def take_merge_lock(self) -> bool:
        """One merger when shards finish together: the first to create merge.lock merges (a lock
        left by a process that died is taken over)."""
        lock = os.path.join(self.parts, "merge.lock")
        for _ in range(2):
            try:
                fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
                os.write(fd, str(os.getpid()).encode())
                os.close(fd)
                return True
            except FileExistsError:
                try:
                    pid = int(open(lock).read() or 0)
                    os.kill(pid, 0)
                    return pid == os.getpid()  # a live merger: leave it to that one
                except (ValueError, ProcessLookupError, FileNotFoundError):
                    try:
                        os.remove(lock)
                    except FileNotFoundError:
                        pass
                except PermissionError:
                    return False
        return False

    def columns(self, out_path: str, error: type[Exception]) -> dict[str, np.ndarray]:
        """Every chunk's arrays ``keys``, concatenated in chunk order; a missing chunk raises
        ``FileNotFoundError``, a chunk that is not this job's ``error``, each naming the file."""
        missing = [i for i in range(self.n_chunks) if not self.done(i)]
        if missing:
            raise FileNotFoundError(
                f"cannot merge {out_path}: chunks {missing[:10]}{'...' if len(missing) > 10 else ''} "
                f"of {self.n_chunks} are missing in {self.parts}"
            )
        self.open()
        cols: dict[str, list] = {}
        for i in range(self.n_chunks):
            why = self.problem(i)
            if why is not None:
                raise error(
                    f"cannot merge {out_path}: {self.path(i)} is not chunk {i} of this {self.what} ({why}); "
                    f"delete it and run the generation again to re-solve it"
                )
            with np.load(self.path(i)) as z:
                for k in self.keys:
                    cols.setdefault(k, []).append(z[k])
        return {k: np.concatenate(v) for k, v in cols.items()}
