# The checks .ci/run makes after the tests, run before each commit: `pre-commit install` once, in the dev venv.
# Local hooks use the venv's pinned tools (pyproject.toml's [dev]), so no hook repository is fetched.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: ruff check --force-exclude
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format --check
        entry: ruff format --check --force-exclude
        language: system
        types: [python]
      - id: mypy
        name: mypy (pipeline/)
        entry: mypy
        language: system
        pass_filenames: false
        files: ^pipeline/
