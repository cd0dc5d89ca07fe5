#!/usr/bin/env bash
# The README's main command: installs what it needs, builds, and solves the paper's case study
# (seven scenes) with every back-end, writing results/case-study/.
set -euo pipefail
cd "$(dirname "$0")/.."
ISS_WITH_PYTHON=1 bash scripts/install-deps.sh
bash scripts/build.sh
out=results/case-study
mkdir -p "$out"
status=0
for scene in studies/scenes/case-study-*.json; do
  name=$(basename "$scene" .json)
  ./build/iss solve "$scene" --solver all --out "$out/$name.json" | tee "$out/$name.txt" || status=1
done
echo "results in $out/ (exit $status: 1 means some back-end did not converge on some stage; see the tables)"
