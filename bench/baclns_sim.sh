#!/usr/bin/env bash
# Closed-loop throughput of baclns-codegen's evaluator against the BaCLNS package's
# simulate_system, in one table: `bash bench/baclns_sim.sh`.
#
# Creates a virtual environment under target/bench-venv (once) with BaCLNS from PyPI,
# then runs `cargo bench --bench sim`, which finds the venv and times both sides on the
# same closed loops (same law, dt, t_final and initial state). Without the venv the
# bench times baclns-codegen alone.
set -euo pipefail
cd "$(dirname "$0")/.."

. bench/venv.sh

# The machine may pin OpenBLAS to a conservative kernel for older numpy builds; that
# would slow numpy (and so BaCLNS) below what a user sees, so unset both for this run.
exec env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE \
  BACLNS_BENCH_PYTHON="$PWD/$venv/bin/python" \
  cargo bench --bench sim -- "$@"
