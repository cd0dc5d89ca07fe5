#!/usr/bin/env bash
# The scaling benchmark of the Newton back-end: one strand through stages I and II at 20, 200, 2000
# and 20000 edges, into results/scaling/ (installs and builds what it needs first).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup-studies.sh
rm -rf results/scaling
./build/iss study studies/scaling.json --out-root results --no-resume
.venv/bin/python studies/figures/make_figures.py --scaling results/scaling
