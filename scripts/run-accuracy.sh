#!/usr/bin/env bash
# Accuracy against run time (issues 7, 16): newton on variant 1 with the paper's rules, with
# interpolated crossings and with the consistent forms (interpolated crossings, support clamps), and on
# variant 2 with the consistent forms (docs/accuracy.md), at 21 ... 2688 edges x tolerances 1e-4 ...
# 1e-10 (studies/accuracy.json), then the Richardson analysis: results/accuracy/accuracy.md and
# results/accuracy/figures/accuracy.png. Re-runs everything (no resume).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup-studies.sh
start=$(date +%s)
rm -rf results/accuracy
./build/iss study studies/accuracy.json --out-root results --no-resume
.venv/bin/python studies/figures/accuracy.py results/accuracy --scene studies/scenes/case-study-v1.json \
  --scene studies/scenes/case-study-v1-interpolated.json --scene studies/scenes/case-study-v1-consistent.json \
  --scene studies/scenes/case-study-v2-consistent.json
echo "accuracy study finished in $(( $(date +%s) - start )) s: results/accuracy/accuracy.md"
