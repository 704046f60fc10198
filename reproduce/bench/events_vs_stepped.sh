#!/usr/bin/env bash
# The event arena against the stepped one, interleaved in the same minutes: one `ncs-des bench --arena
# SCENARIO` with physics = "stepped", then one with "events" (the order swapped every other round),
# ROUNDS times; prints simulated s per wall s of each and their ratio per round, then the median ratio.
# Usage: ROUNDS=8 TRIALS=60 reproduce/bench/events_vs_stepped.sh [SCENARIO]
scenario=${1:-scenarios/phototaxis.toml}
bench() { .venv/bin/ncs-des bench --arena "$scenario" --trials "${TRIALS:-60}" --repeat 1 --set world.physics="$1" \
          | grep "^best" | sed 's/best: //; s/ simulated.*//; s/,//g'; }
ratios=()
for i in $(seq 1 "${ROUNDS:-8}"); do
  if (( i % 2 )); then s=$(bench stepped); e=$(bench events); else e=$(bench events); s=$(bench stepped); fi
  r=$(python3 -c "print(f'{$e / $s:.2f}')")
  ratios+=("$r")
  echo "round $i: stepped $s, events $e simulated s per wall s: events/stepped $r"
done
python3 -c "import statistics, sys; r = [float(x) for x in sys.argv[1:]]; print(f'median events/stepped {statistics.median(r):.2f} (min {min(r):.2f}, max {max(r):.2f}) over {len(r)} rounds')" "${ratios[@]}"
