#!/bin/bash
# Stops what scripts/slurm/start-local-slurm.sh started, by the daemons' pid files.
set -uo pipefail
for f in /run/slurmd.pid /run/slurmctld.pid /run/munge/munged.pid; do
  [[ -s $f ]] && kill "$(cat "$f")" 2>/dev/null && echo "stopped $(basename "$f" .pid)"
done
exit 0
