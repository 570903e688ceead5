# pre-commit hooks: `.venv/bin/pre-commit install` once, then they run on every `git commit`.
# Local hooks with the project's own tools (make install puts them in .venv): no network, and the
# same versions as `make lint`.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: .venv/bin/ruff check --force-exclude
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format
        entry: .venv/bin/ruff format --force-exclude
        language: system
        types: [python]
      - id: mypy
        name: mypy (src/, pyproject.toml [tool.mypy])
        entry: .venv/bin/mypy
        language: system
        types: [python]
        pass_filenames: false
