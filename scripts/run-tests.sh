#!/usr/bin/env bash
# The README's test command: installs the Debian packages, builds, runs the Catch2 suite through CTest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
cd build
ctest --output-on-failure -j "$(nproc)"
