#!/usr/bin/env bash
# Learning over the link against pure simulation: 5 runs x TRIALS trials of
# scenarios/phototaxis-robot.toml at --speed SPEED against one `ncs-des robot serve`
# (seeds 1-5, one replicate each, PARALLEL of them at once), then the same 5 runs of
# scenarios/phototaxis.toml in pure simulation (run.trials=TRIALS, seeds 1-5);
# the histories go to OUT, the numbers (reproduce/robot/link_numbers.py) to stdout.
# Usage: [OUT=/work/measure/robot] [SPEED=10] [TRIALS=100] [PARALLEL=5] reproduce/robot/link_learning.sh
# Run from the repository root after the README's install command.
set -euo pipefail
if [[ "${1:-}" == "--help" || "${1:-}" == "-h" ]]; then
  sed -n '2,8p' "$0" | sed 's/^# \{0,1\}//' | sed '1s/^/usage: /'
  exit 0
fi
out=${OUT:-/work/measure/robot}
speed=${SPEED:-10}
trials=${TRIALS:-100}
ncs=.venv/bin/ncs-des
mkdir -p "$out"
"$ncs" robot serve scenarios/phototaxis-robot.toml --address tcp://127.0.0.1:0 --speed "$speed" \
  > "$out/serve.out" 2> "$out/serve.err" &
server=$!
trap 'kill "$server" 2> /dev/null || true' EXIT
for _ in $(seq 200); do  # the server's first line names its port
  grep -q '^listening on ' "$out/serve.out" 2> /dev/null && break
  sleep 0.1
done
address=$(head -1 "$out/serve.out" | awk '{print $3}')
echo "server at $address, speed $speed" >&2
parallel=${PARALLEL:-5}
pids=()
for seed in 1 2 3 4 5; do
  if (( ${#pids[@]} >= parallel )); then wait "${pids[0]}"; pids=("${pids[@]:1}"); fi
  "$ncs" run scenarios/phototaxis-robot.toml -o "$out/link-seed$seed.h5" --force --no-progress \
    --set world.address="$address" --set run.runs=1 --set run.seed=$seed --set run.trials="$trials" \
    > "$out/link-seed$seed.log" 2>&1 &
  pids+=($!)
done
for pid in "${pids[@]}"; do wait "$pid"; done
kill "$server"; wait "$server" 2> /dev/null || true
for seed in 1 2 3 4 5; do
  "$ncs" run scenarios/phototaxis.toml -o "$out/sim-seed$seed.h5" --force --no-progress \
    --set run.runs=1 --set run.seed=$seed --set run.trials="$trials" > "$out/sim-seed$seed.log" 2>&1
done
.venv/bin/python reproduce/robot/link_numbers.py --speed "$speed" \
  --link "$out"/link-seed{1,2,3,4,5}.h5 --sim "$out"/sim-seed{1,2,3,4,5}.h5
