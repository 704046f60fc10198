#!/usr/bin/env bash
# Speed of two checkouts (each with its README install in .venv) measured side by side: each round runs
# the same `ncs-des bench ARGS` in both at once, one per core (taskset), swapping cores every round, so
# that both see the same moments of a noisy shared machine; prints each round's two figures and their ratio.
# Usage: ROUNDS=8 reproduce/bench/paired_bench.sh OLD_CHECKOUT NEW_CHECKOUT [bench arguments...]
old=$1 new=$2; shift 2
figure() { grep "^best" | head -1 | sed 's/best: //; s/ .*//; s/,//g'; }
for i in $(seq 1 ${ROUNDS:-8}); do
  a=$((i % 2)) b=$(((i + 1) % 2))
  (cd "$old" && taskset -c $a .venv/bin/python -m ncs_des.cli bench "$@" | figure > /tmp/paired-old.$$) &
  (cd "$new" && taskset -c $b .venv/bin/python -m ncs_des.cli bench "$@" | figure > /tmp/paired-new.$$) &
  wait
  o=$(cat /tmp/paired-old.$$) n=$(cat /tmp/paired-new.$$)
  echo "round $i: old $o new $n ratio $(python3 -c "print(f'{$n / $o:.3f}')")"
done
rm -f /tmp/paired-old.$$ /tmp/paired-new.$$
