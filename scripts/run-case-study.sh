#!/usr/bin/env bash
# The README's main command: installs what it needs, builds, runs the case-study solver comparison
# (studies/case-study.json: seven scenes x every back-end) and the tolerance sweep on variant 1
# (studies/work-precision.json), the paper's overlap pair against the vector form
# (studies/paper-overlap.json), and draws the figures. Writes results/case-study/,
# results/work-precision/ and results/paper-overlap/; re-runs everything (no resume), so the folders are this command's output.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup-studies.sh
start=$(date +%s)
for study in case-study work-precision paper-overlap; do
  rm -rf "results/$study"
  ./build/iss study "studies/$study.json" --out-root results --no-resume
done
.venv/bin/python studies/figures/make_figures.py results/case-study --work-precision results/work-precision
echo "main job finished in $(( $(date +%s) - start )) s: results/case-study/summary.md, results/case-study/figures/"
