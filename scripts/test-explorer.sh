#!/usr/bin/env bash
# The explorer in a real browser (docs/explorer.md), part of the README's test command: installs
# Debian's chromium when missing (install-deps.sh with ISS_WITH_BROWSER=1) and the pinned explorer
# packages into the project's .venv (which holds the iss package), then loads the page headless,
# moves a handle through the page's controls and checks that a new converged shape is shown.
# Screenshots: results/explorer/. Prints the seconds it took.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$SECONDS
ISS_WITH_BROWSER=1 bash scripts/install-deps.sh
bash scripts/setup-venv.sh python/requirements-explore.txt
.venv/bin/python python/tests/browser_explorer.py --out results/explorer
echo "test-explorer: $((SECONDS - start)) s"
