#!/usr/bin/env bash
# From simulation to the robot (docs/results.md, "From simulation to the robot"): train phototaxis in the arena
# for 300 trials (1 run, seed 1), export its final rule-base, then run SCENARIO for 50 trials from that
# rule-base (learner.init_from) and from scratch, 5 runs each (seeds 11..15 for both), and write the mean
# time to goal per 10-trial block of both to OUT.
# Usage: bash reproduce/robot/sim_to_robot.sh [SCENARIO [OUT [WORK]]]   (from the checkout)
#   SCENARIO  the continuation's scenario (default scenarios/phototaxis.toml; the robot's:
#             scenarios/phototaxis-robot.toml, with its robot or `ncs-des robot serve` listening)
#   OUT       the numbers file (default reproduce/robot/sim-to-sim.txt)
#   WORK      folder for the histories (default sim-to-robot/); a training history there is reused
set -euo pipefail
if [[ "${1:-}" == "--help" || "${1:-}" == "-h" ]]; then
  sed -n '2,10p' "$0" | sed 's/^# \{0,1\}//'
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
from=() scratch=()
for seed in 11 12 13 14 15; do
  common=(--set run.runs=1 --set run.seed=$seed --set run.trials=50 --set run.exploit_trials=0 --no-progress --force)
  $bin/ncs-des run "$scenario" "${common[@]}" --set "learner.init_from=$(realpath "$rules")" \
    -o "$work/$stem-from-rules-$seed.h5" > /dev/null
  $bin/ncs-des run "$scenario" "${common[@]}" -o "$work/$stem-scratch-$seed.h5" > /dev/null
  from+=("$work/$stem-from-rules-$seed.h5") scratch+=("$work/$stem-scratch-$seed.h5")
done
join() { local IFS=,; echo "$*"; }
{
  echo "# bash reproduce/robot/sim_to_robot.sh $scenario $out $work"
  echo "# training: ncs-des run scenarios/phototaxis.toml --set run.runs=1 --set run.seed=1 --set run.trials=300"
  echo "# export:   ncs-des export $train --run 0 -o $rules"
  echo "# then $scenario, 50 trials, seeds 11..15, from the rule-base (learner.init_from) and from scratch"
  echo "# mean time to goal (s) per 10-trial block over the 5 runs (in brackets: the sd of the runs' block means)"
  echo "# .venv/bin/python reproduce/robot/block_means.py from-rules=... scratch=..."
  $bin/python reproduce/robot/block_means.py "from-rules=$(join "${from[@]}")" "scratch=$(join "${scratch[@]}")"
} > "$out"
cat "$out"
