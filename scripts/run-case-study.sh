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
# Each study runs as ISS_STUDY_JOBS slices in parallel (default: one per core), then is merged into
# the tables one process would write. A slice holds whole problems: the back-ends of a problem take
# their repeats in turn in one process, so the timing ratios are measured within one run
# (docs/studies.md, "Sharding"). ISS_STUDY_JOBS=1 runs each study in one process.
jobs=${ISS_STUDY_JOBS:-$(nproc)}
for study in case-study work-precision paper-overlap; do
  rm -rf "results/$study"
  if [[ $jobs -le 1 ]]; then
    ./build/iss study "studies/$study.json" --out-root results --no-resume
    continue
  fi
  pids=()
  logs=$(mktemp -d)
  for k in $(seq 1 "$jobs"); do
    ./build/iss study "studies/$study.json" --out-root results --shard "$k/$jobs" > "$logs/$k.log" 2>&1 &
    pids+=($!)
  done
  for pid in "${pids[@]}"; do wait "$pid" || { tail -n 20 "$logs"/*.log; echo "a slice of $study failed (logs above)"; exit 1; }; done
  rm -rf "$logs"
  ./build/iss study "studies/$study.json" --out-root results --merge
done
.venv/bin/python studies/figures/make_figures.py results/case-study --work-precision results/work-precision
echo "main job finished in $(( $(date +%s) - start )) s: results/case-study/summary.md, results/case-study/figures/"
