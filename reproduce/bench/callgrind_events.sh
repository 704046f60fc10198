#!/usr/bin/env bash
# Instructions (valgrind callgrind: deterministic, whatever else the machine does) of
# `ncs-des bench --arena SCENARIO` with physics = "stepped" and "events", at two run lengths each;
# the difference between the lengths is the cost of the extra trials alone (start-up cancels out),
# printed with the simulated seconds of those trials and the instructions per simulated second.
# Usage: reproduce/bench/callgrind_events.sh [SHORT LONG [SCENARIO]]
short=${1:-5}; long=${2:-40}; scenario=${3:-scenarios/phototaxis.toml}
for physics in stepped events; do
  declare -A ins sim
  for n in $short $long; do
    out=$(OPENBLAS_NUM_THREADS=1 valgrind --tool=callgrind --callgrind-out-file=/dev/null \
          .venv/bin/ncs-des bench --arena "$scenario" --trials "$n" --repeat 1 --set world.physics="$physics" 2>&1)
    ins[$n]=$(echo "$out" | grep -E "Collected" | sed 's/^.*Collected : //')
    sim[$n]=$(echo "$out" | grep -E "^  run 1:" | sed 's/^  run 1: //; s/ simulated s.*//; s/,//g')
    echo "$physics $n trials: ${ins[$n]} instructions, ${sim[$n]} simulated s"
  done
  python3 -c "d = ${ins[$long]} - ${ins[$short]}; s = ${sim[$long]} - ${sim[$short]}; print(f'$physics trials $short-$long: {d:,} instructions over {s:,.0f} simulated s: {d / s / 1e6:.2f} M instructions per simulated s')"
done
