"""The front door and the docs stay true: the README is short, every page the site lists exists,
every Python example parses and every name it imports from uavswarm exists, and the README's
Python example runs. (``mkdocs build --strict`` in CI checks the links and the API reference.)"""

import ast
import importlib
import os
import re

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DOCS = os.path.join(ROOT, "docs")
PAGES = sorted(os.path.join(d, f) for d, _, fs in os.walk(DOCS) for f in fs if f.endswith(".md"))
README = os.path.join(ROOT, "README.md")


def _blocks(path):
    return re.findall(r"```python\n(.*?)```", open(path, encoding="utf-8").read(), re.S)


def test_readme_is_a_front_door():
    lines = open(README, encoding="utf-8").read().splitlines()
    assert len(lines) <= 200, f"README.md has {len(lines)} lines; the depth belongs in docs/"


def test_the_site_lists_existing_pages():
    nav = re.findall(r":\s*([\w/.-]+\.md)\s*$", open(os.path.join(ROOT, "mkdocs.yml")).read(), re.M)
    assert len(nav) >= 10
    missing = [p for p in nav if not os.path.exists(os.path.join(DOCS, p))]
    assert not missing, missing


@pytest.mark.parametrize("path", [README, *PAGES], ids=lambda p: os.path.relpath(p, ROOT))
def test_examples_parse_and_import(path):
    for block in _blocks(path):
        tree = ast.parse(block)
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("uavswarm"):
                mod = importlib.import_module(node.module)
                for alias in node.names:
                    name = alias.name
                    if not hasattr(mod, name):
                        importlib.import_module(f"{node.module}.{name}")  # a submodule


def test_readme_example_runs():
    """The README's Python example, as written, scores its 100,000 swarms."""
    (block,) = [b for b in _blocks(README) if "link_metrics" in b]
    scope: dict = {}
    exec(compile(block, "README.md", "exec"), scope)
    assert scope["m"].fitness.shape == (100_000,)
    assert bool((scope["m"].fitness > 0).all())


@pytest.mark.parametrize("path", [README, *PAGES], ids=lambda p: os.path.relpath(p, ROOT))
def test_every_named_uavswarm_object_exists(path):
    """Every `uavswarm.a.b.c` the page names (in backticks, outside code blocks) is a module or an
    attribute of one: a move that leaves a page naming the old place fails here."""
    text = re.sub(r"```.*?```", "", open(path, encoding="utf-8").read(), flags=re.S)
    names = {n for n in re.findall(r"`(uavswarm(?:\.\w+)+)", text) if "mutmut" not in n}  # mutants are no objects
    missing = []
    for name in sorted(names):
        parts = name.split(".")
        for cut in range(len(parts), 0, -1):  # the longest importable prefix, then attributes
            try:
                obj = importlib.import_module(".".join(parts[:cut]))
            except ImportError:
                continue
            try:
                for attr in parts[cut:]:
                    obj = getattr(obj, attr)
            except AttributeError:
                missing.append(name)
            break
        else:
            missing.append(name)
    assert not missing, missing
