#!/usr/bin/env bash
# Whole-process times and peak memory of the command line on the benchmark chains (issue
# #16, goals 4, 5 and 7): the textbook sin chain's `law --format json` at n = 12 and
# `--target c` at n = 7 and 16, the BaCLNS recursion's `check` at n = 32, and the peak RSS
# of `--target c` at n = 32 for both chains and both methods.
#
#   bash bench/chains_cli.sh [RUNS]     # RUNS per timed row, default 20
#
# Times are the mean wall time of RUNS back-to-back runs in ms with the release binary
# (`cargo build --release`); RSS is the maximum resident set size GNU time reports. Run it
# on a quiet machine.
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:-20}
cargo --quiet build --release
bin=$PWD/target/release/baclns-codegen
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT

# chain FAMILY N METHOD: writes the system file and prints its path.
chain() {
  local family=$1 n=$2 method=$3 f="$dir/$1_$2_$3.toml"
  {
    printf 'name = "chain%s"\nstates = [' "$n"
    for ((i = 1; i <= n; i++)); do printf '"x%s"%s' "$i" "$([[ $i -lt $n ]] && echo ', ')"; done
    printf ']\ninput = "u"\n[dynamics]\n'
    for ((i = 1; i < n; i++)); do
      if [[ $family == sin ]]; then
        printf 'x%s = "sin(x%s) + x%s"\n' "$i" "$i" "$((i + 1))"
      else
        printf 'x%s = "x%s^2 + x%s"\n' "$i" "$i" "$((i + 1))"
      fi
    done
    if [[ $family == sin ]]; then
      printf 'x%s = "cos(x1)*x%s + u"\n' "$n" "$n"
    else
      printf 'x%s = "x1*x%s + u"\n' "$n" "$n"
    fi
    printf '[controller]\nmethod = "%s"\n' "$method"
  } >"$f"
  echo "$f"
}

mean_ms() {
  local start end
  start=$(date +%s%N)
  for ((i = 0; i < runs; i++)); do "$@" >/dev/null 2>&1; done
  end=$(date +%s%N)
  echo "scale=1; ($end - $start) / $runs / 1000000" | bc
}

rss_mb() {
  /usr/bin/time -f '%M' -o "$dir/rss" "$@" >/dev/null 2>&1
  echo "scale=1; $(cat "$dir/rss") / 1024" | bc
}

echo "CPU: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //'), $(nproc) cores; $(date -u +%Y-%m-%d); $runs runs per timed row"
echo
echo "| case | command | goal | ms |"
echo "|---|---|---|---:|"
echo "| sin, backstepping, n = 12 | law --format json | <= 40 ms | $(mean_ms "$bin" law --format json "$(chain sin 12 backstepping)") |"
echo "| sin, backstepping, n = 7 | --target c | <= 15 ms | $(mean_ms "$bin" --target c -o "$dir/out" "$(chain sin 7 backstepping)") |"
echo "| sin, backstepping, n = 16 | --target c | <= 150 ms | $(mean_ms "$bin" --target c -o "$dir/out" "$(chain sin 16 backstepping)") |"
echo "| square, baclns, n = 32 | check | <= 100 ms | $(mean_ms "$bin" check "$(chain square 32 baclns)") |"
echo "| sin, baclns, n = 32 | check | <= 100 ms | $(mean_ms "$bin" check "$(chain sin 32 baclns)") |"
echo
echo "| case | command | goal | peak RSS (MB) |"
echo "|---|---|---|---:|"
for family in square sin; do
  for method in backstepping baclns; do
    echo "| $family, $method, n = 32 | --target c | <= 30 MB | $(rss_mb "$bin" --target c -o "$dir/out" "$(chain $family 32 $method)") |"
  done
done
