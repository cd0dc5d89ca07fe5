#!/usr/bin/env bash
# The stress tests of issues 7 and 18: installs what it needs, builds if needed, runs the stress
# studies, then writes results/stress/report.md and results/stress/figures/ from their runs.csv
# (scripts/stress/report.py) with the metamorphic suite's section (scripts/stress/metamorphic.py).
#   scripts/run-stress.sh                   every study below, afresh (no resume)
#   scripts/run-stress.sh --metamorphic     only the metamorphic suite; the report takes the other
#                                           studies' runs.csv as they are in results/
# Studies: studies/stress.json, studies/stress/large.json, studies/stress/budgeted.json,
# studies/stress/perturbed.json (into results/stress, -large, -budgeted, -perturbed), and the
# metamorphic suite generated from its seed into studies/stress/metamorphic/
# (scripts/make-metamorphic-scenes.py; not committed, the same bytes every time) and run into
# results/stress-metamorphic and results/stress-metamorphic-peers. Long runs go under nice.
# Prints the wall time of each study and of the whole.
set -euo pipefail
cd "$(dirname "$0")/.."
only_metamorphic=0
[[ ${1:-} == --metamorphic ]] && only_metamorphic=1
bash scripts/setup-studies.sh
start=$(date +%s)
run_study() {  # NAME FILE
  local t0
  t0=$(date +%s)
  rm -rf "results/$1"
  nice -n 10 ./build/iss study "$2" --out-root results --no-resume
  echo "$1: $(( $(date +%s) - t0 )) s"
}
if [[ $only_metamorphic -eq 0 ]]; then
  for pair in stress:studies/stress.json stress-large:studies/stress/large.json \
              stress-budgeted:studies/stress/budgeted.json stress-perturbed:studies/stress/perturbed.json; do
    run_study "${pair%%:*}" "${pair#*:}"
  done
fi
suite=studies/stress/metamorphic
python3 scripts/make-metamorphic-scenes.py --out "$suite"
run_study stress-metamorphic "$suite/metamorphic.json"
run_study stress-metamorphic-peers "$suite/metamorphic-peers.json"
.venv/bin/python scripts/stress/metamorphic.py --manifest "$suite/manifest.json" --out results/stress \
  --iss build/iss results/stress-metamorphic results/stress-metamorphic-peers
.venv/bin/python scripts/stress/report.py --out results/stress --include results/stress/metamorphic.md \
  results/stress/runs.csv results/stress-large/runs.csv results/stress-budgeted/runs.csv \
  results/stress-perturbed/runs.csv
echo "stress tests finished in $(( $(date +%s) - start )) s: results/stress/report.md, results/stress/figures/"
