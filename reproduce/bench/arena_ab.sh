#!/usr/bin/env bash
# `ncs-des bench --arena` of two checkouts, alternating, ROUNDS rounds (default 3), each its own .venv;
# each line: the bench's figure and the process's CPU seconds (/usr/bin/time), the one to compare on a
# loaded machine.  Usage: [ROUNDS=3] [TRIALS=1000] arena_ab.sh OLD_CHECKOUT NEW_CHECKOUT [SCENARIO]
set -euo pipefail
old=$(cd "$1" && pwd); new=$(cd "$2" && pwd); scenario=${3:-scenarios/phototaxis.toml}
for _ in $(seq "${ROUNDS:-3}"); do
  for side in "$old" "$new"; do
    out=$(cd "$side" && { /usr/bin/time -f "cpu %U user %S sys" .venv/bin/ncs-des bench --arena "$scenario" \
      --trials "${TRIALS:-1000}" --repeat 1 2>&1; } | grep -E "run 1|cpu" | tr -s ' \n' ' ')
    echo "$(date +%T) $(git -C "$side" rev-parse --short HEAD): $out"
  done
done
