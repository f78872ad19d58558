# pre-commit install  (once); then every commit is linted, formatted and type-checked as .ci/run does
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: ruff check --fix
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format
        entry: ruff format
        language: system
        types: [python]
      - id: mypy
        name: mypy (engine, runs, ensemble, analysis, campaign)
        entry: mypy
        language: system
        types: [python]
        pass_filenames: false
