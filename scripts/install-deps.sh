#!/usr/bin/env bash
# Installs the Debian 12 packages the build needs, skipping those already present.
# Idempotent: a second run installs nothing. Needs root (or sudo) only when something is missing.
set -euo pipefail

PACKAGES=(
  g++ cmake ninja-build pkg-config git
  libeigen3-dev          # Eigen 3.4
  coinor-libipopt-dev    # Ipopt 3.11 with MUMPS (pkg-config: ipopt)
  libnlopt-cxx-dev       # NLopt 2.7, C++ API
  libceres-dev           # Ceres 2.1
  libgsl-dev             # GSL 2.7 (elliptic integrals, multimin)
  catch2                 # Catch2 v3
  nlohmann-json3-dev     # JSON
  libcli11-dev           # command line
  libbenchmark-dev       # Google Benchmark
  libsuitesparse-dev     # CHOLMOD etc.
)
if [[ "${ISS_WITH_PYTHON:-0}" == 1 ]]; then
  PACKAGES+=(python3 python3-venv python3-dev)  # python3-dev: the headers the package's module builds against
fi
if [[ "${ISS_WITH_BROWSER:-0}" == 1 ]]; then
  PACKAGES+=(chromium)   # the explorer's browser test and latency benchmark (scripts/test-explorer.sh)
fi

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if ((${#missing[@]} == 0)); then
  echo "install-deps: all ${#PACKAGES[@]} Debian packages present"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
