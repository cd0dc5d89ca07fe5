#!/usr/bin/env bash
# The explorer's latency benchmark (docs/explorer.md): a case-study scene on the page, Debian's
# chromium connected headless, 200 handle moves re-solved and pushed; writes
# results/explorer/latency.csv and latency.md. Needs the iss package in .venv (the test command
# installs it). Extra arguments go to bench/explorer_latency.py (--moves, --scene, --seed).
set -euo pipefail
cd "$(dirname "$0")/.."
ISS_WITH_BROWSER=1 bash scripts/install-deps.sh
bash scripts/setup-venv.sh python/requirements-explore.txt
nice -n 10 .venv/bin/python bench/explorer_latency.py --out results/explorer "$@"
