#!/usr/bin/env bash
# The generated scenes of studies/weaves.json (studies/scenes/weaves/): plain weaves 4 x 4 ... 20 x 20
# (the 20 x 20 with 100 edges a strand) and triaxial weaves of 4 and 8 strands a family, every other
# parameter the generator's default (docs/weaves.md). The same command makes the same bytes.
set -euo pipefail
cd "$(dirname "$0")/.."
iss=${ISS:-build/iss}
out=studies/scenes/weaves
mkdir -p "$out"
for n in 4 8 12 16; do
  "$iss" generate plain-weave --rows "$n" --cols "$n" --out "$out/plain-${n}x${n}.json"
done
"$iss" generate plain-weave --rows 20 --cols 20 --edges 100 --out "$out/plain-20x20.json"
for n in 4 8; do
  "$iss" generate triaxial --strands "$n" --out "$out/triaxial-${n}.json"
done
