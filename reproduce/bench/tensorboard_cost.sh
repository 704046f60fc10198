#!/usr/bin/env bash
# Cost of the tensorboard observer: the same short Woods1 run (one replicate, 3,000 trials) without and with
# `[record] observers = ["tensorboard"]` (its default, every trial), interleaved ROUNDS times (default 5), each
# pair on the same moment of a shared machine; prints each round's two wall times (seconds, whole command) and
# their ratio, then the medians and the median ratio.  Needs the track extra (pip install -e '.[track]').
# Usage: ROUNDS=5 bash reproduce/bench/tensorboard_cost.sh [extra --set values...]
# e.g.   bash reproduce/bench/tensorboard_cost.sh params.tensorboard.every=10
if [ "$1" = "--help" ] || [ "$1" = "-h" ]; then sed -n '2,7p' "$0" | sed 's/^# \{0,1\}//'; exit 0; fi
set -e
cd "$(dirname "$0")/../.."
extra=()
for s in "$@"; do extra+=(--set "$s"); done
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
run() {  # run NAME [--set ...]: the command's wall time in seconds
  local t0 t1
  t0=$(date +%s.%N)
  .venv/bin/ncs-des run scenarios/woods1.toml -o "$work/$1.h5" --force --no-progress --runs 1 \
    --set run.trials=3000 --set run.exploit_trials=300 "${@:2}" > /dev/null
  t1=$(date +%s.%N)
  python3 -c "print(f'{$t1 - $t0:.3f}')"
}
: > "$work/ratios"
for i in $(seq 1 "${ROUNDS:-5}"); do
  plain=$(run plain)
  rm -rf "$work/tb.tb"
  tb=$(run tb --set 'record.observers=["tensorboard"]' "${extra[@]}")
  ratio=$(python3 -c "print(f'{$tb / $plain:.3f}')")
  echo "round $i: without $plain s, with $tb s, ratio $ratio"
  echo "$plain $tb" >> "$work/ratios"
done
python3 - "$work/ratios" <<'PY'
import statistics, sys
rows = [tuple(map(float, line.split())) for line in open(sys.argv[1])]
plain, tb = statistics.median(r[0] for r in rows), statistics.median(r[1] for r in rows)
print(f"median: without {plain:.3f} s, with {tb:.3f} s; median ratio {statistics.median(b / a for a, b in rows):.3f}")
PY
