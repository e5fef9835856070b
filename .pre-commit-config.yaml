# pre-commit install  (then every commit runs these on its staged files)
# The hooks use the ruff of the project's environment (.venv, pinned in pyproject's dev extra),
# so the hook and CI agree and nothing is downloaded.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: .venv/bin/ruff check --fix
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format
        entry: .venv/bin/ruff format
        language: system
        types: [python]
