# The checks of tests/test_style.py before each commit, with the tools installed in the
# environment (pip install -e '.[test]'): pre-commit install, then they run on `git commit`
# (all files: pre-commit run --all-files). Configuration of each tool: pyproject.toml.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff (lint)
        entry: ruff check ppc_mujoco benchmarks tests examples
        language: system
        types: [python]
        pass_filenames: false
      - id: mypy
        name: mypy (types)
        entry: python -m mypy
        language: system
        types: [python]
        pass_filenames: false
      - id: lint-imports
        name: lint-imports (the layers point one way)
        entry: lint-imports
        language: system
        types: [python]
        pass_filenames: false
