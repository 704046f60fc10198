#!/usr/bin/env bash
# Interleaved arena speed comparison of two checkouts (each with its README install in .venv):
# one `ncs-des bench --arena SCENARIO` run per checkout, alternating, ROUNDS times; prints simulated s per wall s.
# Usage: ROUNDS=6 TRIALS=40 reproduce/bench/interleave_arena.sh OLD_CHECKOUT NEW_CHECKOUT [SCENARIO]
scenario=${3:-scenarios/phototaxis.toml}
for i in $(seq 1 ${ROUNDS:-6}); do
  for repo in "$1" "$2"; do
    r=$(cd "$repo" && .venv/bin/python -m ncs_des.cli bench --arena "$scenario" --trials ${TRIALS:-40} --repeat ${REPEAT:-1} | grep "^best" | sed 's/best: //; s/ simulated.*//; s/,//g')
    echo "$(basename "$repo") $r"
  done
done
