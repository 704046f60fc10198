#!/usr/bin/env bash
# Interleaved speed comparison of two checkouts (each with its README install in .venv):
# one `ncs-des bench` run per checkout, alternating, ROUNDS times; prints whole-run steps/s.
# Usage: ROUNDS=10 reproduce/bench/interleave_bench.sh OLD_CHECKOUT NEW_CHECKOUT
for i in $(seq 1 ${ROUNDS:-8}); do
  for repo in "$1" "$2"; do
    r=$(cd "$repo" && .venv/bin/python -m ncs_des.cli bench --trials ${TRIALS:-4000} --repeat ${REPEAT:-1} | grep "whole run" | sed 's/best: //; s/ environment.*//; s/,//g')
    echo "$(basename "$repo") $r"
  done
done
