#!/usr/bin/env bash
# Runs the examples of examples/ into examples-out/ (not committed): the case study solve, the handle
# sweep with its energy and stability plot (matplotlib), a weave exported to Rhino and glTF. Builds
# and installs the package as the test command does.
set -euo pipefail
cd "$(dirname "$0")/.."
ISS_WITH_PYTHON=1 bash scripts/install-deps.sh
bash scripts/setup-venv.sh studies/requirements.txt python/requirements.txt
bash scripts/build.sh -DISS_BUILD_PYTHON=ON -DPython_EXECUTABLE="$PWD/.venv/bin/python"
.venv/bin/python -m pip install --quiet --disable-pip-version-check --no-build-isolation --no-deps \
  --config-settings=build-dir=build .
mkdir -p examples-out
.venv/bin/python examples/case_study.py --out examples-out/case-study-v1.json
.venv/bin/python examples/handle_sweep.py --out examples-out/handle-sweep.png
.venv/bin/python examples/export_rhino.py --out examples-out/weave.3dm
