"""Small validators shared by the configuration dataclasses (messages name the class and field)."""

from __future__ import annotations

import dataclasses


def require_ints(obj, keys, minimum: int = 1, *, allow_none: bool = False) -> None:
    """Raise ValueError unless each field in ``keys`` is an int >= ``minimum`` (or None when allowed)."""
    for key in keys:
        v = getattr(obj, key)
        if allow_none and v is None:
            continue
        if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
            tail = " or None" if allow_none else ""
            raise ValueError(f"{key} must be an int >= {minimum}{tail}, got {v!r} ({type(obj).__qualname__})")


def check_keys(cls, d: dict) -> None:
    """Raise ValueError for keys of ``d`` that are not fields of the dataclass ``cls``."""
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(d) - names)
    if unknown:
        raise ValueError(f"unknown {cls.__name__} key(s) {unknown}; expected some of {sorted(names)}")
