#!/usr/bin/env bash
# The stress tests of issue 7: installs what it needs, builds if needed, runs the four stress studies
# (studies/stress.json, studies/stress/large.json, studies/stress/budgeted.json,
# studies/stress/perturbed.json) into results/stress, results/stress-large, results/stress-budgeted
# and results/stress-perturbed, then writes results/stress/report.md and results/stress/figures/
# from their runs.csv (scripts/stress/report.py). Re-runs everything (no resume), so the folders are
# this command's output. Prints the wall time of each study and of the whole.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup-studies.sh
start=$(date +%s)
# The report goes into results/stress/, so that study runs first and the report last.
for pair in stress:studies/stress.json stress-large:studies/stress/large.json \
            stress-budgeted:studies/stress/budgeted.json stress-perturbed:studies/stress/perturbed.json; do
  name=${pair%%:*} file=${pair#*:}
  t0=$(date +%s)
  rm -rf "results/$name"
  ./build/iss study "$file" --out-root results --no-resume
  echo "$name: $(( $(date +%s) - t0 )) s"
done
.venv/bin/python scripts/stress/report.py --out results/stress \
  results/stress/runs.csv results/stress-large/runs.csv results/stress-budgeted/runs.csv \
  results/stress-perturbed/runs.csv
echo "stress tests finished in $(( $(date +%s) - start )) s: results/stress/report.md, results/stress/figures/"
