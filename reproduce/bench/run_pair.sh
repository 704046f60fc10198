#!/usr/bin/env bash
# Whole `ncs-des run` wall time of two checkouts (each with its README install
# in .venv), alternating old and new ROUNDS times in the same minutes (who goes
# first alternates too): what a change to writing, checkpointing or packing
# costs end to end.
# Usage: ROUNDS=6 reproduce/bench/run_pair.sh OLD_CHECKOUT NEW_CHECKOUT SCENARIO.toml [--set KEY=VALUE ...]
# Prints one line a round: old seconds, new seconds, new/old; then the median ratio.
set -euo pipefail
old=$(cd "$1" && pwd); new=$(cd "$2" && pwd); scenario=$(realpath "$3"); shift 3
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
one() {  # CHECKOUT [ARGS] -> wall seconds of one run
  local repo=$1; shift
  local t0; t0=$(date +%s%N)
  "$repo/.venv/bin/ncs-des" run "$scenario" -o "$tmp/out.h5" --force --no-progress "$@" > /dev/null
  local t1; t1=$(date +%s%N)
  rm -rf "$tmp"/out.h5*
  python3 -c "print(f'{($t1 - $t0) / 1e9:.2f}')"
}
ratios=()
for i in $(seq 1 "${ROUNDS:-6}"); do
  if (( i % 2 )); then a=$(one "$old" "$@"); b=$(one "$new" "$@"); else b=$(one "$new" "$@"); a=$(one "$old" "$@"); fi
  r=$(python3 -c "print(f'{$b / $a:.3f}')"); ratios+=("$r")
  echo "$a $b $r"
done
python3 -c "import statistics, sys; print('median new/old', statistics.median(map(float, sys.argv[1:])))" "${ratios[@]}"
