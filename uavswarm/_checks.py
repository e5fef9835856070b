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


def check_device(device, key: str = "device") -> str:
    """``device`` as a string, or ValueError naming ``key`` when it is not 'cpu' / 'cuda[:k]' or
    asks for a CUDA device torch does not see."""
    import torch

    name = str(device)
    if name not in ("cpu", "cuda") and not (name.startswith("cuda:") and name[5:].isdigit()):
        raise ValueError(f"{key}: expected 'cpu' or 'cuda[:k]', got {device!r}")
    if name.startswith("cuda"):
        if not torch.cuda.is_available():
            raise ValueError(
                f"{key}: {name!r} asked for, but torch sees no CUDA device (torch {torch.__version__}); use 'cpu'"
            )
        k = int(name[5:]) if ":" in name else 0
        if k >= torch.cuda.device_count():
            raise ValueError(f"{key}: {name!r} asked for, but torch sees {torch.cuda.device_count()} CUDA device(s)")
    return name


#: the keys of a per-rule table of settings (``by_rule``)
RULE_KEYS = ("rule1", "rule2", "rule3")


def check_by_rule(by_rule, names, key: str = "by_rule") -> dict:
    """A per-rule table of differences (``by_rule``: "rule1" .. "rule3" -> {setting: value}) as a
    plain dict of dicts, each setting one of ``names``; else ``ValueError``, naming ``key``."""
    if not isinstance(by_rule, dict):
        raise ValueError(f"{key} must map collision rules to settings, got {by_rule!r}")
    fixed = {}
    for rule, changes in by_rule.items():
        if rule not in RULE_KEYS:
            raise ValueError(f"{key}: keys are {list(RULE_KEYS)}, got {rule!r}")
        if not isinstance(changes, dict) or set(changes) - set(names):
            bad = sorted(set(changes) - set(names)) if isinstance(changes, dict) else changes
            raise ValueError(f"{key}.{rule}: unknown setting(s) {bad}; expected some of {sorted(names)}")
        fixed[rule] = dict(changes)
    return fixed
