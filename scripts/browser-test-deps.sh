#!/usr/bin/env bash
# What the browser tests (tests/frontend) need besides the Python packages:
# axe-core from the npm registry, into frontend/tests-node/node_modules (never served).
# The browser is Debian's chromium (/usr/bin/chromium, `apt-get install chromium`):
# Playwright never downloads one here.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v npm >/dev/null; then
  echo "browser-test-deps: npm is missing (apt-get install npm)" >&2
  exit 1
fi
if [ ! -f frontend/tests-node/node_modules/axe-core/axe.min.js ]; then
  npm install --prefix frontend/tests-node --no-audit --no-fund --loglevel=error
fi
[ -x /usr/bin/chromium ] || echo "browser-test-deps: /usr/bin/chromium is missing (apt-get install chromium)" >&2
echo "browser-test deps: frontend/tests-node/node_modules/axe-core/axe.min.js"
