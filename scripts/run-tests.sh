#!/usr/bin/env bash
# The README's test command: installs the Debian packages and the project's .venv, builds everything
# (with the Python module), runs the Catch2 suite through CTest, then installs the Python package
# into .venv from the same build directory (nothing is compiled again) and runs its pytest suite,
# and last the explorer's browser test (scripts/test-explorer.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
ISS_WITH_PYTHON=1 bash scripts/install-deps.sh
bash scripts/setup-venv.sh python/requirements.txt
bash scripts/build.sh -DISS_BUILD_PYTHON=ON -DPython_EXECUTABLE="$PWD/.venv/bin/python"
(cd build && ctest --output-on-failure -j "$(nproc)")
python_start=$SECONDS
echo "== Python package (pip install into .venv from build/, then pytest) =="
.venv/bin/python -m pip install --quiet --disable-pip-version-check --no-build-isolation --no-deps --config-settings=build-dir=build .
ISS_REQUIRE_CLI=1 ISS_REQUIRE_RHINO=1 .venv/bin/python -m pytest -q python/tests
echo "run-tests: Python package install and tests $((SECONDS - python_start)) s"
echo "== the explorer in a browser (Debian chromium, headless, Playwright) =="
bash scripts/test-explorer.sh
