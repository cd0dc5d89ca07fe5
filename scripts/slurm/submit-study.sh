#!/bin/bash
# Submits a study as a SLURM job array of N slices and, after all of them succeed, the merge that
# writes runs.csv, histories.csv and summary.md (scripts/slurm/README.md).
#   bash scripts/slurm/submit-study.sh STUDY N [OUT_ROOT]
set -euo pipefail
if [[ $# -lt 2 ]] || ! [[ "$2" =~ ^[1-9][0-9]*$ ]]; then
  echo "usage: $0 STUDY N [OUT_ROOT]   (N slices, N >= 1)" >&2
  exit 2
fi
cd "$(dirname "$0")/../.."
study=$1
slices=$2
out_root=${3:-results}
iss=${ISS:-build/iss}
logs="$out_root/slurm-logs"  # the tasks' output files, beside the study's folder
mkdir -p "$logs"
array=$(sbatch --parsable --array=1-"$slices" --export=ALL,ISS="$iss" --output="$logs/%x-%A_%a.out" \
  scripts/slurm/study-array.sbatch "$study" "$out_root")
merge=$(sbatch --parsable --dependency=afterok:"$array" --job-name=iss-merge --output="$logs/%x-%j.out" \
  --wrap "$iss study $study --out-root $out_root --merge")
echo "array job $array ($slices slices), merge job $merge; output in $logs/"
