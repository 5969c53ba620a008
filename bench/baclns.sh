#!/usr/bin/env bash
# baclns-codegen against the BaCLNS package in one markdown table: derivation time,
# generated-code size and closed-loop simulation throughput: `bash bench/baclns.sh`.
#
# Creates a virtual environment under target/bench-venv (once) with BaCLNS and SymPy from
# PyPI, then runs `cargo bench --bench baclns`, which derives every case with both tools
# (BaCLNS capped at BACLNS_BENCH_CAP seconds per case, default 120; chains up to
# BENCH_MAX_N states, default 8), times both whole processes as a user runs them (our
# command line against BaCLNS's Python process), and simulates the paper's six systems
# with both (BACLNS_BENCH_SIM=0 skips the simulations).
set -euo pipefail
cd "$(dirname "$0")/.."

. bench/venv.sh

# The machine may pin OpenBLAS to a conservative kernel for older numpy builds; that
# would slow numpy (and so BaCLNS's simulation) below what a user sees, so unset both.
exec env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE \
  BACLNS_BENCH_PYTHON="$PWD/$venv/bin/python" cargo bench --bench baclns -- "$@"
