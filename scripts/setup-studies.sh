#!/usr/bin/env bash
# What every study command needs first: the Debian packages (with python3-venv), the Release build,
# and the project's .venv with the pinned packages (scripts/setup-venv.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
ISS_WITH_PYTHON=1 bash scripts/install-deps.sh
bash scripts/build.sh
bash scripts/setup-venv.sh
