#!/usr/bin/env bash
# Builds the test suite with AddressSanitizer + UndefinedBehaviorSanitizer (g++, -DISS_SANITIZE=ON,
# RelWithDebInfo) into build-asan/ and runs it; any sanitizer report fails the run.
#   scripts/run-sanitizers.sh            the whole Catch2 suite
#   scripts/run-sanitizers.sh "[scene]"  only the tests matching a Catch2 test spec
# Exit code: the suite's (0 = all passed, no sanitizer report).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=$root/build-asan
jobs=${ISS_JOBS:-2}
bash "$root/scripts/install-deps.sh"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_CXX_COMPILER=g++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DISS_SANITIZE=ON -DISS_BUILD_BENCHMARKS=OFF -DISS_BUILD_TESTS=ON >/dev/null
cmake --build "$build" -j"$jobs" --target iss_tests iss
# halt_on_error / abort_on_error: the first report ends the run with a failure. detect_leaks is on.
# Catch2 runs in-process, so one report fails the suite; the exit code is non-zero either way.
export ASAN_OPTIONS=halt_on_error=1:abort_on_error=1:detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1
export UBSAN_OPTIONS=halt_on_error=1:abort_on_error=1:print_stacktrace=1
cd "$root"
"$build/iss_tests" "$@"
