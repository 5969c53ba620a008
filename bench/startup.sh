#!/usr/bin/env bash
# Whole-process times of the command line as a user runs it: the process floor
# (`--version` against /bin/true), `check`, `law --format json` and `--target c` on the
# BaCLNS paper's six systems. Builds the default (PIE, dynamically linked) release binary
# and the distributed one (`cargo dist`: static, non-PIE) and times both.
#
#   bash bench/startup.sh [RUNS]     # RUNS per row, default 500
#
# Each figure is the mean wall time of RUNS back-to-back runs, in ms (one process at a
# time, output to /dev/null). Run it on a quiet machine: other processes on the cores
# show up directly in these sub-millisecond figures.
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:-500}
cargo --quiet build --release
cp target/release/baclns-codegen /tmp/baclns-codegen-pie
cargo --quiet dist
cp target/release/baclns-codegen /tmp/baclns-codegen-static
out=$(mktemp -d)

mean_ms() {
  local start end
  start=$(date +%s%N)
  for ((i = 0; i < runs; i++)); do "$@" >/dev/null 2>&1 || true; done
  end=$(date +%s%N)
  echo "scale=3; ($end - $start) / $runs / 1000000" | bc
}

echo "CPU: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //'), $(nproc) cores; $(date -u +%Y-%m-%d); $runs runs per row"
echo
printf '| %-32s | %10s | %10s |\n' "command" "PIE ms" "static ms"
printf '|%s|%s|%s|\n' "$(printf -- '-%.0s' {1..34})" "$(printf -- '-%.0s' {1..12})" "$(printf -- '-%.0s' {1..12})"
printf '| %-32s | %10s | %10s |\n' "/bin/true" "$(mean_ms /bin/true)" ""
printf '| %-32s | %10s | %10s |\n' "--version" "$(mean_ms /tmp/baclns-codegen-pie --version)" "$(mean_ms /tmp/baclns-codegen-static --version)"
for f in examples/paper_*.toml; do
  s=$(basename "$f" .toml)
  for cmd in "check" "law --format json" "--target c -o $out"; do
    # shellcheck disable=SC2086
    printf '| %-32s | %10s | %10s |\n' "$s: ${cmd%% -o*}" \
      "$(mean_ms /tmp/baclns-codegen-pie $cmd "$f")" "$(mean_ms /tmp/baclns-codegen-static $cmd "$f")"
  done
done
rm -rf "$out"
