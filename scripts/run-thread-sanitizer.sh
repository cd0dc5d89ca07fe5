#!/usr/bin/env bash
# Builds the library, the CLI and the tests with ThreadSanitizer (g++, -fsanitize=thread, -O1) into
# build-tsan/ and runs what runs on several threads: the test cases tagged [threads] and [kkt] (a
# stage's strands and groups on three threads against one; a pipeline stopped early, one that
# throws with a verdict still running, one with a stage cache; the shared KKT analyses built by two
# threads at once; the supernodal factorisation's tasks on 2 and 3 threads against one), then
# `iss solve` with --threads of a requested accuracy (each stage's verdict beside the later stages'
# solves, every level) and of a 4 x 4 weave (its stage III's factorisations on the threads). A report fails the run; a
# solve that ends unconverged (exit code 1) does not, since what is checked here is the threads.
# What TSan sees is this project's code: the system's SuiteSparse (the verdict's large
# least-squares blocks go through SPQR) and BLAS are not instrumented. Not part of CI (a third
# build); run it after a change to what the pipeline does on threads. ISS_JOBS: build jobs (all cores).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=$root/build-tsan
bash "$root/scripts/install-deps.sh"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_CXX_COMPILER=g++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" -DCMAKE_CXX_FLAGS="-fsanitize=thread" \
  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=thread" -DISS_BUILD_BENCHMARKS=OFF -DISS_BUILD_TESTS=ON >/dev/null
cmake --build "$build" -j"${ISS_JOBS:-$(nproc)}" --target iss_tests iss
export TSAN_OPTIONS=halt_on_error=1:abort_on_error=1
"$build/iss_tests" "[threads],[kkt]"
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
# Exit code 0 or 1 (converged or not) and no report on stderr: a time limit no TSan slowdown reaches.
solve() {
  local scene=$1 rc=0
  shift
  "$build/iss" solve "$root/studies/scenes/$scene" --time-limit 3600 "$@" --out "$out/result.json" \
    >/dev/null 2>"$out/stderr" || rc=$?
  if ((rc > 1)) || grep -q "ThreadSanitizer" "$out/stderr"; then
    cat "$out/stderr" >&2
    echo "run-thread-sanitizer: iss solve $scene $*: exit code $rc" >&2
    exit 1
  fi
}
solve case-study-v1-consistent.json --accuracy 1e-3 --threads 2
solve weaves/plain-4x4.json --threads 0
echo "run-thread-sanitizer: no report"
