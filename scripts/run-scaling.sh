#!/usr/bin/env bash
# The scaling benchmark of the Newton back-end: one strand through stages I and II at 20 ... 20 000
# edges and stage I at 200 000 (studies/scaling.json, studies/scaling-200k.json), into
# results/scaling/ (installs and builds what it needs first). Run it on an otherwise idle machine:
# its times are the benchmark.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup-studies.sh
rm -rf results/scaling results/scaling-200k
./build/iss study studies/scaling.json --out-root results --no-resume
./build/iss study studies/scaling-200k.json --out-root results --no-resume
.venv/bin/python studies/figures/scaling.py results/scaling results/scaling results/scaling-200k
