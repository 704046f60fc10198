#!/usr/bin/env bash
# Interleaved speed comparison of two checkouts (each with its README install in .venv):
# one `ncs-des bench` run per checkout, alternating, ROUNDS times; prints whole-run steps/s, or with
# FIGURE=cpu the steps per CPU-second after the first 1,000 trials (the best of REPEAT runs).
# Usage: ROUNDS=10 [FIGURE=cpu] [REPEAT=3] reproduce/bench/interleave_bench.sh OLD_CHECKOUT NEW_CHECKOUT
for i in $(seq 1 ${ROUNDS:-8}); do
  for repo in "$1" "$2"; do
    pattern="whole run"; [ "${FIGURE:-}" = cpu ] && pattern="per CPU-second"
    r=$(cd "$repo" && .venv/bin/python -m ncs_des.cli bench --trials ${TRIALS:-4000} --repeat ${REPEAT:-1} | grep "best:.*$pattern" | sed 's/best: //; s/ environment.*//; s/,//g')
    echo "$(basename "$repo") $r"
  done
done
