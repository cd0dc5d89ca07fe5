#!/usr/bin/env bash
# Builds the test suite with AddressSanitizer + UndefinedBehaviorSanitizer (g++, -DISS_SANITIZE=ON)
# into build-asan/ and runs it; any sanitizer report fails the run.
#   scripts/run-sanitizers.sh            the sanitizer suite: every test but the hidden ones and the
#                                        two solver-bound groups it is built without (tests/CMakeLists.txt);
#                                        the stationarity tests stop at 2000 edges here, not 20 000
#   scripts/run-sanitizers.sh "[scene]"  only the tests matching a Catch2 test spec
# The tests run in ISS_JOBS processes at once (default 2), each a share of the test cases, round robin.
# -O1, as the sanitizers' documentation advises: it finds the same errors as -O2 (sometimes more) and
# compiles in about 60 % of the time. NDEBUG as in the release build.
# Exit code: 0 when every process passed with no sanitizer report.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=$root/build-asan
jobs=${ISS_JOBS:-2}
bash "$root/scripts/install-deps.sh"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_CXX_COMPILER=g++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -DNDEBUG" -DISS_SANITIZE=ON -DISS_BUILD_BENCHMARKS=OFF \
  -DISS_BUILD_TESTS=ON >/dev/null
cmake --build "$build" -j"$jobs" --target iss_tests iss
# halt_on_error / abort_on_error: the first report ends its process with a failure. detect_leaks is on.
export ASAN_OPTIONS=halt_on_error=1:abort_on_error=1:detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1
export UBSAN_OPTIONS=halt_on_error=1:abort_on_error=1:print_stacktrace=1
cd "$root"
shards=$build/shards
rm -rf "$shards"
mkdir -p "$shards"
# Catch2's listing exits with the number of test cases it lists, not 0.
{ "$build/iss_tests" --list-test-names-only "$@" || true; } | sed '/^$/d' >"$shards/all.txt"
total=$(wc -l <"$shards/all.txt")
if ((total == 0)); then
  echo "run-sanitizers: no test case matches '$*'" >&2
  exit 2
fi
# Round robin into the shares; a comma in a name is escaped, or the runner splits the name there.
awk -v n="$jobs" -v dir="$shards" '{ gsub(/,/, "\\,"); print > (dir "/shard-" (NR - 1) % n ".txt") }' "$shards/all.txt"
# Every listed test case must be in exactly one share and run there: a name the runner did not match
# would pass in silence.
listed=0
for f in "$shards"/shard-*.txt; do
  listed=$((listed + $({ "$build/iss_tests" -f "$f" --list-test-names-only || true; } | sed '/^$/d' | wc -l)))
done
if ((listed != total)); then
  echo "run-sanitizers: the shares list $listed test cases, not the $total matched" >&2
  exit 2
fi
echo "run-sanitizers: $total test cases in $jobs processes"
pids=()
for f in "$shards"/shard-*.txt; do
  "$build/iss_tests" -f "$f" >"${f%.txt}.log" 2>&1 &
  pids+=($!)
done
status=0
for k in "${!pids[@]}"; do
  if wait "${pids[$k]}"; then rc=0; else rc=$?; fi
  log=$shards/shard-$k.log
  if ((rc != 0)); then
    status=1
    echo "== share $k of $jobs: FAILED (exit code $rc) =="
    cat "$log"
  else
    echo "== share $k of $jobs: $(tail -n 2 "$log" | head -n 1)"
  fi
done
exit "$status"
