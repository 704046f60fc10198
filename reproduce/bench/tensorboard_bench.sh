#!/usr/bin/env bash
# Cost of the tensorboard observer as `ncs-des bench` sees it: the same bench without and with
# `--set 'record.observers=["tensorboard"]'` (at its default rate: every trial until
# 2026-12-24, every 10th since), alternating ROUNDS times (default 8),
# the order swapped every round (off-on, on-off, ...) so that neither side always runs first on a shared machine;
# each run in a scratch folder (the observer's files go to ncs-des.tb/ there). Prints each round's two "best"
# figures (steps/s whole run, or simulated s per s with --arena) and their ratio on/off (below 1: slower with the
# observer), then the medians, the median ratio and the ratios' range.  ON: further KEY=VALUE items (space-separated)
# for the runs with the observer only, e.g. its parameters.  Needs the track extra.
# Usage: ROUNDS=8 [ON="KEY=VALUE ..."] bash reproduce/bench/tensorboard_bench.sh [bench arguments...]
# e.g.   ROUNDS=10 bash reproduce/bench/tensorboard_bench.sh
#        ROUNDS=10 bash reproduce/bench/tensorboard_bench.sh --arena scenarios/phototaxis.toml --trials 60
#        ROUNDS=10 ON=params.tensorboard.every=10 bash reproduce/bench/tensorboard_bench.sh
if [ "$1" = "--help" ] || [ "$1" = "-h" ]; then sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//'; exit 0; fi
set -e
cd "$(dirname "$0")/../.."
repo=$(pwd)
args=()
for a in "$@"; do  # a scenario file named from the checkout: as a path from the scratch folder
  if [ -f "$a" ]; then args+=("$repo/$a"); else args+=("$a"); fi
done
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
figure() {  # figure off|on: the first "best:" figure of one bench run
  local dir="$work/$1"
  rm -rf "$dir" && mkdir "$dir"
  if [ "$1" = on ]; then
    set -- --set 'record.observers=["tensorboard"]'
    for s in ${ON:-}; do set -- "$@" --set "$s"; done
  else
    set --
  fi
  (cd "$dir" && "$repo/.venv/bin/ncs-des" bench "${args[@]}" "$@") | grep -m1 '^best: ' | sed 's/best: //; s/ .*//; s/,//g'
}
: > "$work/rows"
for i in $(seq 1 "${ROUNDS:-8}"); do
  if [ $((i % 2)) = 1 ]; then off=$(figure off); on=$(figure on); else on=$(figure on); off=$(figure off); fi
  echo "round $i: off $off on $on ratio $(python3 -c "print(f'{$on / $off:.3f}')")"
  echo "$off $on" >> "$work/rows"
done
python3 - "$work/rows" <<'PY'
import statistics, sys
rows = [tuple(map(float, line.split())) for line in open(sys.argv[1])]
ratios = [on / off for off, on in rows]
print(f"median: off {statistics.median(r[0] for r in rows):,.0f}, on {statistics.median(r[1] for r in rows):,.0f}; "
      f"median ratio on/off {statistics.median(ratios):.3f}, range {min(ratios):.3f}-{max(ratios):.3f} "
      f"({len(rows)} rounds)")
PY
