"""Fingerprints of configurations: a short hash of their canonical JSON form, the same on every
machine for equal values. Artefact names and metadata carry them (``uavswarm.artifacts``)."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math


def plain(obj):
    """A JSON-able copy: dataclasses -> dicts, tuples -> lists, non-finite floats -> strings."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        to_dict = getattr(obj, "to_dict", None)
        if callable(to_dict):
            return plain(to_dict())
        return {f.name: plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, dict):
        return {str(k): plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [plain(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return repr(obj)
    if obj is None or isinstance(obj, (bool, int, float, str)):
        return obj
    raise TypeError(f"cannot fingerprint a {type(obj).__name__}: {obj!r}")


def fingerprint(obj, length: int = 12) -> str:
    """sha256 of the canonical JSON of ``plain(obj)``, first ``length`` hex digits."""
    text = json.dumps(plain(obj), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:length]
