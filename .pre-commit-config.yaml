# pre-commit install  (then every commit is linted as CI lints it)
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
      - id: import-contracts
        name: import contracts (import-linter)
        entry: lint-imports
        language: system
        pass_filenames: false
        types: [python]
