#!/usr/bin/env bash
# Runs the readers' fuzzers (libFuzzer + ASan + UBSan) for a bounded time:
#   scripts/run-fuzzer.sh [SECONDS] [TARGET ...]     TARGET: scene, result (default: both), SECONDS each (default 120)
#   scripts/run-fuzzer.sh --budget TOTAL [TARGET ...] TOTAL seconds in all, installing and building included:
#                                                     the targets share what is left, at least 5 s each (CI's smoke run)
# Configures its own build-fuzz/ with clang, seeds each target's corpus (build-fuzz/corpus-TARGET/,
# kept between runs, so several runs add up to one campaign) from the committed files:
#   scene:  studies/scenes, studies/stress/scenes, tests/data/invalid-scenes, tests/data/hostile
#   result: tests/data/results, tests/data/hostile/results
# and writes any crashing input to build-fuzz/crashes/. libFuzzer's log of each run goes to
# build-fuzz/TARGET.log (its final stats: executions, coverage, corpus size; results/fuzz/ records
# the campaign). Exit code: 0 when no target found anything, else the first failing target's.
# ISS_FUZZ_EXTRA: more libFuzzer flags (e.g. "-runs=100000"). ISS_FUZZ_RECORD=1 appends each run to
# results/fuzz/runs.csv (scripts/fuzz_record.py), with ISS_FUZZ_NOTE as its note.
set -euo pipefail
began=$(date +%s)
seconds=120 budget=0
if [[ $# -gt 1 && $1 == --budget && $2 =~ ^[0-9]+$ ]]; then budget=$2; shift 2
elif [[ $# -gt 0 && $1 =~ ^[0-9]+$ ]]; then seconds=$1; shift; fi
targets=("$@")
[[ ${#targets[@]} -eq 0 ]] && targets=(scene result)
root=$(cd "$(dirname "$0")/.." && pwd)
build=$root/build-fuzz
# clang 14 with its libFuzzer/sanitizer runtime (libclang-rt-14-dev: clang does not pull it in, and
# without it the link fails), besides the packages of the main build.
for p in clang libclang-rt-14-dev; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    echo "run-fuzzer: installing $p"
    SUDO=""; [[ $(id -u) -ne 0 ]] && SUDO="sudo"
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "$p" >/dev/null ||
      { DEBIAN_FRONTEND=noninteractive $SUDO apt-get update -qq && $SUDO apt-get install -y -qq --no-install-recommends "$p" >/dev/null; }
  fi
done
bash "$root/scripts/install-deps.sh"
command -v clang++ >/dev/null || { echo "run-fuzzer: clang++ not found after installing clang" >&2; exit 2; }
cmake -S "$root/fuzz" -B "$build" -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build "$build" -j2 --target $(printf 'fuzz_%s_reader ' "${targets[@]}")
mkdir -p "$build/crashes"
if [[ $budget -gt 0 ]]; then
  left=$(( budget - ($(date +%s) - began) ))
  seconds=$(( left / ${#targets[@]} ))
  (( seconds < 5 )) && seconds=5
  echo "run-fuzzer: $(( $(date +%s) - began )) s to install and build; $seconds s per target"
fi

# libFuzzer dictionaries: JSON's tokens and each format's keys and words.
common_dict=('"{"' '"}"' '"["' '"]"' '":"' '","' '"\\\""' '"true"' '"false"' '"null"' '"1e308"' '"-0"' 
  '"1e-320"' '"NaN"')
scene_dict=('"\"format\""' '"\"iss-scene/1\""' '"\"strands\""' '"\"crossings\""' '"\"defaults\""' 
  '"\"material\""' '"\"edges\""' '"\"length\""' '"\"start\""' '"\"end\""' '"\"order\""' '"\"handle\""' 
  '"\"offset\""' '"\"twist_end_deg\""' '"\"twist_start_deg\""' '"\"torsion\""' '"\"thin-strip\""' 
  '"\"saint-venant\""' '"\"E\""' '"\"nu\""' '"\"width\""' '"\"thickness\""' '"\"id\""' '"\"name\""' '">"')
result_dict=('"\"format\""' '"\"iss-result/1\""' '"\"scene\""' '"\"solver\""' '"\"formulation\""' 
  '"\"overlap\""' '"\"vector\""' '"\"paper\""' '"\"stages\""' '"\"stage\""' '"\"elastica\""' '"\"twisted\""' 
  '"\"interlaced\""' '"\"status\""' '"\"converged\""' '"\"energy\""' '"\"bending\""' '"\"twisting\""' 
  '"\"total\""' '"\"max_constraint_violation\""' '"\"kkt_residual\""' '"\"strands\""' '"\"id\""' 
  '"\"rest_edge_length\""' '"\"bending_stiffness\""' '"\"twisting_stiffness\""' '"\"vertices\""' 
  '"\"directors\""' '"\"overlaps\""' '"\"top\""' '"\"bottom\""' '"\"top_vertex\""' '"\"bottom_vertex\""' 
  '"\"offset\""' '"\"name\""')

export ASAN_OPTIONS=${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
status=0
for t in "${targets[@]}"; do
  case $t in
    scene) seeds=(studies/scenes studies/stress/scenes tests/data/invalid-scenes tests/data/hostile); words=("${common_dict[@]}" "${scene_dict[@]}") ;;
    result) seeds=(tests/data/results tests/data/hostile/results); words=("${common_dict[@]}" "${result_dict[@]}") ;;
    *) echo "run-fuzzer: unknown target '$t' (scene, result)" >&2; exit 2 ;;
  esac
  corpus=$build/corpus-$t
  mkdir -p "$corpus"
  for d in "${seeds[@]}"; do
    find "$root/$d" -maxdepth 1 -type f -name '*.json' -exec cp -f {} "$corpus/" \;
  done
  printf '%s\n' "${words[@]}" >"$build/$t.dict"
  echo "run-fuzzer: $t for $seconds s, corpus $corpus ($(ls "$corpus" | wc -l) files), log $build/$t.log"
  # -rss_limit_mb: no reader may need 2 GB for any input; -max_len lets inputs grow to 64 kB.
  rc=0
  (cd "$build" && ./fuzz_"$t"_reader "$corpus" -dict="$build/$t.dict" -max_total_time="$seconds" -max_len=65536 \
    -rss_limit_mb=2048 -timeout=10 -artifact_prefix="$build/crashes/$t-" -print_final_stats=1 ${ISS_FUZZ_EXTRA:-} \
    >"$build/$t.log" 2>&1) || rc=$?
  grep -E '^stat::|^#[0-9]+.*(DONE|cov:)' "$build/$t.log" | tail -8
  # ISS_FUZZ_RECORD=1: the run is one row of the campaign's record, results/fuzz/runs.csv.
  [[ ${ISS_FUZZ_RECORD:-0} == 1 ]] && python3 "$root/scripts/fuzz_record.py" "$build/$t.log" "$t" "$seconds" --note "${ISS_FUZZ_NOTE:-}"
  if [[ $rc -ne 0 ]]; then
    echo "run-fuzzer: $t FOUND A PROBLEM (exit $rc): see $build/$t.log and $build/crashes/" >&2
    [[ $status -eq 0 ]] && status=$rc
  fi
done
exit $status
