"""The package's architecture, checked over its import graph (read from the source with ``ast``):

- each layer imports only the layers below it: base helpers (``uavswarm._checks``, ``_fingerprint``,
  ``_io``, ``threads``), then physics, problems, planners, learning, workflows;
- no import circle between modules;
- no module imports a private (``_``-prefixed) name of another module: what two modules share is
  public and documented where it lives; benchmarks and scripts use public names too (the tests
  may look inside).
"""

import ast
import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PKG = os.path.join(ROOT, "uavswarm")
LAYERS = ["base", "physics", "problems", "planners", "learning", "workflows"]


def _module_name(path: str) -> str:
    rel = os.path.relpath(path, ROOT)[:-3].replace(os.sep, ".")
    return rel[: -len(".__init__")] if rel.endswith(".__init__") else rel


def _modules() -> dict[str, str]:
    out = {}
    for d, _, files in os.walk(PKG):
        for f in files:
            if f.endswith(".py"):
                out[_module_name(os.path.join(d, f))] = os.path.join(d, f)
    return out


MODULES = _modules()


def _layer(module: str) -> str:
    parts = module.split(".")
    if len(parts) == 1:
        return "workflows"  # the package's __init__: the front door re-exports from every layer
    return parts[1] if parts[1] in LAYERS else "base"


def _imports(module: str, path: str) -> list[tuple[str, list[str], int]]:
    """(imported module, names taken from it, line) for every import of the package in ``path``."""
    tree = ast.parse(open(path).read())
    is_pkg = path.endswith("__init__.py")
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".") if is_pkg else module.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if not target.startswith("uavswarm"):
                continue
            names = [a.name for a in node.names]
            # `from pkg import module` imports a module, not a name
            mods = [n for n in names if f"{target}.{n}" in MODULES]
            for m in mods:
                out.append((f"{target}.{m}", [], node.lineno))
            rest = [n for n in names if n not in mods]
            if rest or not mods:
                out.append((target, rest, node.lineno))
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("uavswarm"):
                    out.append((a.name, [], node.lineno))
    return out


GRAPH = {m: _imports(m, p) for m, p in MODULES.items()}


def test_the_graph_was_read():
    """The checks below would pass vacuously on an empty graph."""
    assert len(MODULES) > 30
    assert sum(len(v) for v in GRAPH.values()) > 100
    assert {_layer(m) for m in MODULES} == set(LAYERS)


def test_layers_import_downward_only():
    bad = []
    for m, imps in GRAPH.items():
        if m == "uavswarm":
            continue
        for target, _, line in imps:
            if target == "uavswarm":
                bad.append(f"{m}:{line} imports the package's front door")
            elif LAYERS.index(_layer(target)) > LAYERS.index(_layer(m)):
                bad.append(f"{m}:{line} ({_layer(m)}) imports {target} ({_layer(target)})")
    assert not bad, "\n".join(bad)


def test_no_import_circle():
    edges = {m: {t for t, _, _ in imps if t in MODULES and t != m} for m, imps in GRAPH.items()}
    # a package's __init__ importing its own submodules is not a circle through them
    edges = {m: {t for t in ts if not (m != "uavswarm" and t.startswith(m + "."))} for m, ts in edges.items()}
    edges["uavswarm"] = set()
    state, cycles = {}, []

    def visit(m, stack):
        state[m] = 1
        stack.append(m)
        for t in sorted(edges.get(m, ())):
            if state.get(t) == 1:
                cycles.append(" -> ".join(stack[stack.index(t) :] + [t]))
            elif t not in state:
                visit(t, stack)
        stack.pop()
        state[m] = 2

    for m in sorted(edges):
        if m not in state:
            visit(m, [])
    assert not cycles, "\n".join(cycles)


def test_no_private_name_across_modules():
    bad = []
    for m, imps in GRAPH.items():
        for target, names, line in imps:
            if target not in MODULES:
                continue
            for n in names:
                if n.startswith("_"):
                    bad.append(f"{m}:{line} imports {target}.{n}")
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("folder", ["benchmarks", "scripts"])
def test_private_names_stay_inside(folder):
    """Benchmarks and scripts use the public names."""
    bad = []
    for d, _, files in os.walk(os.path.join(ROOT, folder)):
        for f in files:
            if not f.endswith(".py"):
                continue
            path = os.path.join(d, f)
            for node in ast.walk(ast.parse(open(path).read())):
                if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("uavswarm"):
                    bad += [
                        f"{os.path.relpath(path, ROOT)}:{node.lineno} imports {node.module}.{a.name}"
                        for a in node.names
                        if a.name.startswith("_")
                    ]
    assert not bad, "\n".join(bad)


def test_every_named_entry_point_resolves():
    """Code named by a "module:attribute" string (gymnasium's entry points, rsl-rl's writer class,
    the planner table) is found where the string says: a move that forgets one fails here, not at
    the first run that needs it."""
    import importlib
    import re

    found = []
    for path in MODULES.values():
        for node in ast.walk(ast.parse(open(path).read())):
            if isinstance(node, ast.Constant) and isinstance(node.value, str):
                if re.fullmatch(r"uavswarm(\.\w+)+:\w+", node.value):
                    found.append(node.value)
    assert len(found) >= 6, found
    for name in found:
        module, _, attr = name.partition(":")
        assert hasattr(importlib.import_module(module), attr), name
