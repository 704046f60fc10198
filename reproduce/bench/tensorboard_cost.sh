#!/usr/bin/env bash
# Cost of the tensorboard observer: the same short Woods1 run (one replicate, 3,000 trials) without and with
# `[record] observers = ["tensorboard"]` (its default, every trial), interleaved ROUNDS times (default 5), each
# pair on the same moment of a shared machine; prints each round's two times and their ratio: the run's own
# wall_seconds (the history's runs/0 attribute: the trial loop, where the observer works) and the whole
# command's; then the medians and the median ratios.  Needs the track extra (pip install -e '.[track]').
# Usage: ROUNDS=5 bash reproduce/bench/tensorboard_cost.sh [extra --set values...]
# e.g.   bash reproduce/bench/tensorboard_cost.sh params.tensorboard.every=10
if [ "$1" = "--help" ] || [ "$1" = "-h" ]; then sed -n '2,8p' "$0" | sed 's/^# \{0,1\}//'; exit 0; fi
set -e
cd "$(dirname "$0")/../.."
extra=()
for s in "$@"; do extra+=(--set "$s"); done
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
run() {  # run NAME [--set ...]: "loop seconds, command seconds"
  local t0 t1
  t0=$(date +%s.%N)
  .venv/bin/ncs-des run scenarios/woods1.toml -o "$work/$1.h5" --force --no-progress --runs 1 \
    --set run.trials=3000 --set run.exploit_trials=300 "${@:2}" > /dev/null
  t1=$(date +%s.%N)
  .venv/bin/python -c "import h5py; print(f\"{h5py.File('$work/$1.h5')['runs/0'].attrs['wall_seconds']:.3f} {$t1 - $t0:.3f}\")"
}
: > "$work/ratios"
for i in $(seq 1 "${ROUNDS:-5}"); do
  read -r plain plain_all < <(run plain)
  rm -rf "$work/tb.tb"
  read -r tb tb_all < <(run tb --set 'record.observers=["tensorboard"]' "${extra[@]}")
  echo "round $i: loop without $plain s, with $tb s, ratio $(python3 -c "print(f'{$tb / $plain:.3f}')");" \
       "command without $plain_all s, with $tb_all s, ratio $(python3 -c "print(f'{$tb_all / $plain_all:.3f}')")"
  echo "$plain $tb $plain_all $tb_all" >> "$work/ratios"
done
python3 - "$work/ratios" <<'PY'
import statistics, sys
rows = [tuple(map(float, line.split())) for line in open(sys.argv[1])]
for name, a, b in (("loop", 0, 1), ("command", 2, 3)):
    plain, tb = statistics.median(r[a] for r in rows), statistics.median(r[b] for r in rows)
    ratio = statistics.median(r[b] / r[a] for r in rows)
    print(f"median {name}: without {plain:.3f} s, with {tb:.3f} s; median ratio {ratio:.3f}")
PY
