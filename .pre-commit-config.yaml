# What CI runs (bin/test), on the files a commit changes. Install once: .venv/bin/pre-commit install
# The hooks use the project's own .venv (bin/install), so their versions are the pinned ones.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: .venv/bin/ruff check --force-exclude
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format --check
        entry: .venv/bin/ruff format --check --force-exclude
        language: system
        types: [python]
      - id: mypy
        name: mypy (the changed files, with the project's config)
        entry: .venv/bin/mypy
        language: system
        types: [python]
        exclude: ^(tests|bench|tools)/|/migrations/
      - id: migrations
        name: makemigrations --check
        entry: .venv/bin/python manage.py makemigrations --check --dry-run
        language: system
        pass_filenames: false
        files: (^|/)models\.py$|/migrations/
      - id: fast-tests
        name: bin/test --fast (unit and service tests, no workers, no browser)
        entry: bin/test --fast
        language: system
        pass_filenames: false
        stages: [pre-push]
