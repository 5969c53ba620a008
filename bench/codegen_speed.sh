#!/usr/bin/env bash
# Generated-code speed against the other code generators, one markdown table:
# `bash bench/codegen_speed.sh [--reps N] [--opt -O2] [--cases chain3,paper_jerk,...]
# [--baseline OTHER-BINARY]` (the last adds a column timing another build's code).
#
# Builds the release binary, makes the virtual environment target/bench-venv (bench/venv.sh)
# and adds SymPy, wrenfold, SymForce and CasADi to it from PyPI (once; a package that does
# not install is skipped and the table says so), then runs bench/codegen_speed.py: it
# generates the control law of the sin chain n = 3, 5, 7, 9 and of the paper's six systems
# with every tool, checks each against ours at random points, compiles one C harness with
# gcc -O2 (g++ -O2, rustc -C opt-level=2) and times ns/call. Sources and the harness are
# left in target/codegen-speed/.
set -euo pipefail
cd "$(dirname "$0")/.."

. bench/venv.sh

for spec in wrenfold==0.5.3 symforce==0.12.0 casadi==3.8.2; do
  module=${spec%%==*}
  if ! "$venv/bin/python" -c "import $module" 2>/dev/null; then
    "$venv/bin/pip" install --quiet --disable-pip-version-check "$spec" \
      || echo "note: $spec did not install; its column stays empty" >&2
  fi
done

cargo build --release --quiet --bin baclns-codegen
exec "$venv/bin/python" bench/codegen_speed.py --bin "${CARGO_TARGET_DIR:-target}/release/baclns-codegen" \
  --root . --work target/codegen-speed "$@"
