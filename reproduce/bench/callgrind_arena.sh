#!/usr/bin/env bash
# Instructions (valgrind callgrind, deterministic) of `ncs-des bench --arena SCENARIO` at two run lengths
# per checkout; the difference is the cost of the extra trials alone (start-up cancels out).
# Usage: callgrind_arena.sh CHECKOUT [SHORT LONG [SCENARIO]]
repo=$1; short=${2:-10}; long=${3:-40}; scenario=${4:-scenarios/phototaxis.toml}
for n in $short $long; do
  cd "$repo" && OPENBLAS_NUM_THREADS=1 valgrind --tool=callgrind --callgrind-out-file=/dev/null \
     .venv/bin/python -m ncs_des.cli bench --arena "$scenario" --trials $n --repeat 1 2>&1 | grep -E "Collected" | sed "s/^.*Collected : /$n /"
done
