#!/usr/bin/env bash
# The project's .venv with the pinned packages of the requirement files given (default: both,
# studies/requirements.txt for plotting and python/requirements.txt for the Python package's build
# back-end, pytest and the export readers). A file is installed again only when it changed since
# (a stamp per file in .venv records its checksum). Bytecode is compiled on first import, not here.
set -euo pipefail
cd "$(dirname "$0")/.."
files=("$@")
((${#files[@]})) || files=(studies/requirements.txt python/requirements.txt)
[[ -x .venv/bin/python ]] || python3 -m venv .venv
todo=()
for f in "${files[@]}"; do
  stamp=.venv/.iss-$(echo "$f" | tr '/' '-')
  if [[ ! -f $stamp || $(cat "$stamp") != $(sha256sum <"$f" | cut -d' ' -f1) ]]; then todo+=(-r "$f"); fi
done
if ((${#todo[@]} == 0)); then
  echo "setup-venv: .venv up to date (${files[*]})"
  exit 0
fi
.venv/bin/python -m pip install --quiet --no-compile --disable-pip-version-check "${todo[@]}"
for f in "${files[@]}"; do sha256sum <"$f" | cut -d' ' -f1 >".venv/.iss-$(echo "$f" | tr '/' '-')"; done
