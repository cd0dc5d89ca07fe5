#!/usr/bin/env bash
# Configures and builds everything into build/ (Release): build/iss, build/iss_tests, build/bench_rod.
# Extra arguments go to the configure step. Where ccache is installed it caches the compilations
# (a developer convenience: CI machines start without it, and the build is the same either way).
set -euo pipefail
cd "$(dirname "$0")/.."
launcher=()
if command -v ccache >/dev/null; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release "${launcher[@]}" "$@"
cmake --build build -j "$(nproc)"
