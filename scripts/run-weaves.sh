#!/usr/bin/env bash
# The weaves study (studies/weaves.json) into results/weaves/: generated plain and triaxial weaves,
# newton, ipopt-exact and the budgeted ipopt-lbfgs, then its report and the figure of the largest
# weave (studies/figures/weaves.py). Installs and builds what it needs first; long: run it under nice
# on an otherwise quiet machine if its times are to mean anything.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup-studies.sh
bash scripts/make-weave-scenes.sh
git diff --quiet -- studies/scenes/weaves || echo "run-weaves.sh: note: the generated scenes differ from the committed ones" >&2
rm -rf results/weaves
./build/iss study studies/weaves.json --out-root results --no-resume
.venv/bin/python studies/figures/weaves.py results/weaves studies/weaves.json
