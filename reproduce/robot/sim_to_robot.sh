#!/usr/bin/env bash
# From simulation to the robot (docs/results.md, "From simulation to the robot"): train phototaxis in the arena
# for 300 trials (1 run, seed 1), export its final rule-base, then run SCENARIO for 50 trials from that
# rule-base (learner.init_from) and from scratch, 5 runs each (seeds 11..15 for both), and write the mean
# time to goal per 10-trial block of both to OUT.
# Usage: bash reproduce/robot/sim_to_robot.sh [SCENARIO [OUT [WORK]]]   (from the checkout)
#   SCENARIO  the continuation's scenario (default scenarios/phototaxis.toml; the robot's:
#             scenarios/phototaxis-robot.toml: the script starts `ncs-des robot serve` at SPEED
#             (default 10) on a free port, and the 10 runs go over the link PARALLEL at once, default 10)
#   OUT       the numbers file (default reproduce/robot/sim-to-sim.txt)
#   WORK      folder for the histories (default sim-to-robot/); a training history there is reused
set -euo pipefail
if [[ "${1:-}" == "--help" || "${1:-}" == "-h" ]]; then
  sed -n '2,11p' "$0" | sed 's/^# \{0,1\}//'
  exit 0
fi
scenario=${1:-scenarios/phototaxis.toml}
out=${2:-reproduce/robot/sim-to-sim.txt}
work=${3:-sim-to-robot}
bin=.venv/bin
mkdir -p "$work"
train="$work/train-300.h5"
rules="$work/phototaxis-300-rules.h5"
if [[ ! -f "$train" ]]; then
  $bin/ncs-des run scenarios/phototaxis.toml --set run.runs=1 --set run.seed=1 --set run.trials=300 \
    -o "$train" --no-progress
fi
$bin/ncs-des export "$train" --run 0 -o "$rules" --force
stem=$(basename "$scenario" .toml)
link=()
if grep -q '^kind = "robot"' "$scenario"; then  # over the link: a simulated LinuxBot on a free port
  "$bin/ncs-des" robot serve "$scenario" --address tcp://127.0.0.1:0 --speed "${SPEED:-10}" \
    > "$work/serve.out" 2> "$work/serve.err" &
  server=$!
  trap 'kill "$server" 2> /dev/null || true' EXIT
  for _ in $(seq 200); do grep -q '^listening on ' "$work/serve.out" 2> /dev/null && break; sleep 0.1; done
  link=(--set "world.address=$(head -1 "$work/serve.out" | awk '{print $3}')")
fi
parallel=${PARALLEL:-$(( ${#link[@]} ? 10 : 1 ))}
from=() scratch=() pids=()
for seed in 11 12 13 14 15; do
  common=(--set run.runs=1 --set run.seed=$seed --set run.trials=50 --set run.exploit_trials=0 --no-progress --force
          "${link[@]}")
  for start in from-rules scratch; do
    if (( ${#pids[@]} >= parallel )); then wait "${pids[0]}"; pids=("${pids[@]:1}"); fi
    init=(); [[ $start == from-rules ]] && init=(--set "learner.init_from=$(realpath "$rules")")
    $bin/ncs-des run "$scenario" "${common[@]}" "${init[@]}" -o "$work/$stem-$start-$seed.h5" > /dev/null &
    pids+=($!)
  done
  from+=("$work/$stem-from-rules-$seed.h5") scratch+=("$work/$stem-scratch-$seed.h5")
done
for pid in "${pids[@]}"; do wait "$pid"; done
join() { local IFS=,; echo "$*"; }
{
  echo "# ${link[*]:+SPEED=${SPEED:-10} }bash reproduce/robot/sim_to_robot.sh $scenario $out $work (${link[*]:+over the link to ncs-des robot serve, }$parallel runs at once)"
  echo "# training: ncs-des run scenarios/phototaxis.toml --set run.runs=1 --set run.seed=1 --set run.trials=300"
  echo "# export:   ncs-des export $train --run 0 -o $rules"
  echo "# then $scenario, 50 trials, seeds 11..15, from the rule-base (learner.init_from) and from scratch"
  echo "# mean time to goal (s) per 10-trial block over the 5 runs (in brackets: the sd of the runs' block means)"
  echo "# .venv/bin/python reproduce/robot/block_means.py from-rules=... scratch=..."
  $bin/python reproduce/robot/block_means.py "from-rules=$(join "${from[@]}")" "scratch=$(join "${scratch[@]}")"
} > "$out"
cat "$out"
