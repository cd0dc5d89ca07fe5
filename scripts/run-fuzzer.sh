#!/usr/bin/env bash
# Runs the scene-reader fuzzer for a bounded time: scripts/run-fuzzer.sh [SECONDS] (default 120).
# Configures its own build-fuzz/ with clang (libFuzzer + ASan + UBSan), seeds a scratch corpus with
# studies/scenes, studies/stress/scenes, tests/data/invalid-scenes and tests/data/hostile, and
# writes any crashing input to build-fuzz/crashes/. Exit code: libFuzzer's (0 = no finding).
set -euo pipefail
seconds=${1:-120}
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
cmake --build "$build" -j2 --target fuzz_scene_reader
corpus=$build/corpus
mkdir -p "$corpus" "$build/crashes"
for d in studies/scenes studies/stress/scenes tests/data/invalid-scenes tests/data/hostile; do
  cp -f "$root/$d"/*.json "$corpus/" 2>/dev/null || true
done
dict=$build/json.dict
printf '%s\n' '"{"' '"}"' '"["' '"]"' '":"' '","' '"\\""' '"true"' '"false"' '"null"' '"1e308"' '"-0"' \
  '"\"format\""' '"\"iss-scene/1\""' '"\"strands\""' '"\"crossings\""' '"\"defaults\""' '"\"material\""' \
  '"\"edges\""' '"\"length\""' '"\"start\""' '"\"end\""' '"\"order\""' '"\"handle\""' '"\"offset\""' \
  '"\"twist_end_deg\""' '"\"twist_start_deg\""' '"\"torsion\""' '"\"thin-strip\""' '"\"saint-venant\""' \
  '"\"E\""' '"\"nu\""' '"\"width\""' '"\"thickness\""' '"\"id\""' '"\"name\""' '">"' >"$dict"
export ASAN_OPTIONS=${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
cd "$build"
# -rss_limit_mb: the reader must not need a gigabyte for any input; -max_len lets inputs grow to 64 kB.
exec ./fuzz_scene_reader "$corpus" -dict="$dict" -max_total_time="$seconds" -max_len=65536 \
  -rss_limit_mb=2048 -timeout=10 -artifact_prefix="$build/crashes/" -print_final_stats=1
