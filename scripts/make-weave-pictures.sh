#!/usr/bin/env bash
# The picture of docs/weaves.md: a 6 x 6 plain weave solved by newton, and a triaxial weave of 4
# strands a family, drawn by studies/figures/weave_figure.py. Needs build/iss and the project's
# .venv (scripts/run-case-study.sh makes both).
set -euo pipefail
cd "$(dirname "$0")/.."
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
build/iss generate plain-weave --rows 6 --cols 6 --out "$work/plain.json"
build/iss solve "$work/plain.json" --out "$work/plain-result.json"
build/iss generate triaxial --strands 4 --out "$work/triaxial.json"
.venv/bin/python studies/figures/weave_figure.py "$work/plain.json" docs/weaves-plain.png --result "$work/plain-result.json"
.venv/bin/python studies/figures/weave_figure.py "$work/triaxial.json" docs/weaves-triaxial.png
