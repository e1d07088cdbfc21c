#!/usr/bin/env bash
# Install (scripts/setup.sh) and run the whole test suite, slow tests included.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/system-deps.sh
bash scripts/browser-test-deps.sh
# The shared data and robot model beside the checkout, where they exist.
if [ -d ../shared/menagerie ]; then export MENAGERIE_ROOT="${MENAGERIE_ROOT:-$(cd ../shared/menagerie && pwd)}"; fi
# The linter first (pyproject.toml [tool.ruff]): seconds, and it fails before the hour of tests.
.venv/bin/python -m ruff check .
# The type checker (pyproject.toml [tool.mypy]): a minute or two, and a type error fails the run as a lint error does.
.venv/bin/python -m mypy
exec .venv/bin/python -m pytest -q "$@"
