#!/usr/bin/env bash
# Start the study server from the checkout (after scripts/setup.sh). Uses the
# Menagerie robot model beside the checkout when it is there (offline machines);
# elsewhere mujoco_menagerie downloads it once. Options go to `teleop-study serve`.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -d ../shared/menagerie ]; then export MENAGERIE_ROOT="${MENAGERIE_ROOT:-$(cd ../shared/menagerie && pwd)}"; fi
exec .venv/bin/teleop-study serve "$@"
