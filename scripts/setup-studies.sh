#!/usr/bin/env bash
# What every study command needs first: the Debian packages (with python3-venv), the Release build,
# and the project's .venv with the pinned plotting packages of studies/requirements.txt.
set -euo pipefail
cd "$(dirname "$0")/.."
ISS_WITH_PYTHON=1 bash scripts/install-deps.sh
bash scripts/build.sh
if [[ ! -x .venv/bin/python ]] || ! .venv/bin/python -c "import matplotlib" 2>/dev/null; then
  python3 -m venv .venv
  .venv/bin/pip install --quiet -r studies/requirements.txt
fi
