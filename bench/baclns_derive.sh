#!/usr/bin/env bash
# Derivation time and generated-code size of baclns-codegen against the BaCLNS package, in
# one markdown table: `bash bench/baclns_derive.sh`.
#
# Creates a virtual environment under target/bench-venv (once) with BaCLNS and SymPy from
# PyPI, then runs `cargo bench --bench baclns_derive`, which derives every case with both
# tools (BaCLNS capped at BACLNS_BENCH_CAP seconds per case, default 120; chains up to
# BENCH_MAX_N states, default 8).
set -euo pipefail
cd "$(dirname "$0")/.."

venv=target/bench-venv
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet --disable-pip-version-check "BaCLNS==0.1.1" sympy numpy
fi

exec env BACLNS_BENCH_PYTHON="$PWD/$venv/bin/python" cargo bench --bench baclns_derive -- "$@"
