#!/usr/bin/env bash
# The project's .venv: the pinned packages of studies/requirements.txt (plotting) and
# python/requirements.txt (the package's build back-end, pytest, the export readers). Reinstalls
# only when either list changed since the last run (a stamp in .venv records their checksum).
set -euo pipefail
cd "$(dirname "$0")/.."
stamp=.venv/.iss-requirements
want=$(cat studies/requirements.txt python/requirements.txt | sha256sum | cut -d' ' -f1)
if [[ -x .venv/bin/python && -f $stamp && $(cat "$stamp") == "$want" ]]; then
  echo "setup-venv: .venv up to date"
  exit 0
fi
[[ -x .venv/bin/python ]] || python3 -m venv .venv
.venv/bin/pip install --quiet --disable-pip-version-check -r studies/requirements.txt -r python/requirements.txt
echo "$want" > "$stamp"
