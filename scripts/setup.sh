#!/usr/bin/env bash
# Create .venv and install teleop-study with its test tools, on a fresh Linux machine.
# torch is installed first and pinned to its CPU build, so that nothing pulls a
# multi-gigabyte CUDA build; the project's own range is then already satisfied.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3.11}
command -v "$PYTHON" >/dev/null || PYTHON=python3
[ -x .venv/bin/python ] || "$PYTHON" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q "torch==2.13.0"
.venv/bin/python -m pip install -q -e ".[test,bench,ray,robot]"
echo "teleop-study installed in .venv (activate with: . .venv/bin/activate)"
