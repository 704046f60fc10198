#!/usr/bin/env bash
# What two processes can get from this machine at best: the same pure-Python
# loop run once alone and then twice at once, in alternation.  Throughput with
# two = 2 x alone / both (2.0 on two free cores).  Usage: bash reproduce/bench/cpu_ceiling.sh [ROUNDS]
set -euo pipefail
PY=${PYTHON:-python3}
LOOP='s = 0
for i in range(30_000_000): s += i'
seconds() { local t0=$(date +%s.%N); "$@"; echo "$(date +%s.%N) - $t0" | bc; }
both() { $PY -c "$LOOP" & $PY -c "$LOOP" & wait; }
echo "round  alone_s  both_s  throughput_2_vs_1"
for r in $(seq 1 "${1:-5}"); do
    alone=$(seconds $PY -c "$LOOP")
    two=$(seconds both)
    printf "%5d  %7.2f  %6.2f  %17.3f\n" "$r" "$alone" "$two" "$(echo "2 * $alone / $two" | bc -l)"
done
