#!/usr/bin/env bash
# Builds the library, the CLI and the tests with ThreadSanitizer (g++, -fsanitize=thread, -O1) into
# build-tsan/ and runs what runs on several threads: the test cases tagged [threads] and [kkt] (a
# stage's strands and groups on three threads against one; the shared KKT analyses built by two
# threads at once), then `iss solve` with --threads of a requested accuracy (each stage's verdict
# beside the next stage's solve, every level) and of a 4 x 4 weave. Any report fails the run. Not
# part of CI (a third build); run it after a change to what the pipeline does on threads.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=$root/build-tsan
bash "$root/scripts/install-deps.sh"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_CXX_COMPILER=g++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" -DCMAKE_CXX_FLAGS="-fsanitize=thread" \
  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=thread" -DISS_BUILD_BENCHMARKS=OFF -DISS_BUILD_TESTS=ON >/dev/null
cmake --build "$build" -j"$(nproc)" --target iss_tests iss
export TSAN_OPTIONS=halt_on_error=1:abort_on_error=1
"$build/iss_tests" "[threads],[kkt]"
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
"$build/iss" solve "$root/studies/scenes/case-study-v1-consistent.json" --accuracy 1e-3 --threads 2 \
  --out "$out/accuracy.json" >/dev/null
"$build/iss" solve "$root/studies/scenes/weaves/plain-4x4.json" --threads 0 --out "$out/weave.json" >/dev/null
echo "run-thread-sanitizer: no report"
