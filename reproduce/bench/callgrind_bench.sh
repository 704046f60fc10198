#!/usr/bin/env bash
# Instructions (valgrind callgrind, deterministic) of `ncs-des bench` at two run
# lengths per checkout; the difference is the cost of the extra trials alone.
# Usage: callgrind_bench.sh CHECKOUT [SHORT LONG]
repo=$1; short=${2:-300}; long=${3:-1300}
for n in $short $long; do
  cd "$repo" && valgrind --tool=callgrind --callgrind-out-file=/dev/null \
     .venv/bin/python -m ncs_des.cli bench --trials $n --repeat 1 2>&1 | grep -E "Collected" | sed "s/^.*Collected : /$n /"
done
