#!/bin/bash
# One slice of an `iss study` as a task of a SLURM job array (scripts/slurm/README.md).
#   sbatch --array=1-N scripts/slurm/study-array.sbatch STUDY [OUT_ROOT]
# Task K of the array makes slice K/N (split by problem, never by back-end) into OUT_ROOT/<study>/,
# which every task shares; `iss study STUDY --merge` then writes the tables (submit-study.sh does
# both). Run from the repository's top folder, on a file system the nodes share.
#SBATCH --job-name=iss-study
#SBATCH --cpus-per-task=1
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail
if [[ $# -lt 1 || -z "${SLURM_ARRAY_TASK_ID:-}" ]]; then
  echo "usage: sbatch --array=1-N $0 STUDY [OUT_ROOT]" >&2
  exit 2
fi
if [[ "${SLURM_ARRAY_TASK_MIN:-1}" != 1 ]]; then
  echo "$0: the array must count from 1 (--array=1-N), got --array=${SLURM_ARRAY_TASK_MIN}-${SLURM_ARRAY_TASK_MAX}" >&2
  exit 2
fi
study=$1
out_root=${2:-results}
iss=${ISS:-build/iss}
slices=${SLURM_ARRAY_TASK_COUNT}
echo "$(date -u +%FT%TZ) $(hostname): slice ${SLURM_ARRAY_TASK_ID}/${slices} of ${study}"
exec "$iss" study "$study" --out-root "$out_root" --shard "${SLURM_ARRAY_TASK_ID}/${slices}"
