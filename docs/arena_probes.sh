#!/usr/bin/env bash
# The probes behind docs/results.md, "How the box task got from ~200 s to ~23 s".
# Run from the repository root after the README's install command:
#
#   bash docs/arena_probes.sh short   # the 2-run x 150-trial probes (~45 min on 2 cores)
#   bash docs/arena_probes.sh long    # the 5-run comparisons (~25 min)
#
# Each probe is the shipped scenario plus --set overrides; FIRST puts back the
# settings of the first arena results (commit 9d97d4e): the 0.2 m wheel base,
# N = 400, spreads [0.5, 1.5], discounts phi 0.05 and eta 0.2.  The results
# were measured while the code moved on; rerunning two of them (first-wheel012,
# first-spread025-n1000) with the final code gave the same histories' numbers.
set -euo pipefail
cd "$(dirname "$0")/.."
RUN=.venv/bin/ncs-des
BOX=scenarios/phototaxis-obstacle.toml
FIRST=(--set world.wheel_base=0.2 --set learner.population=400 --set 'params.rbf.spread_init=[0.5,1.5]'
       --set params.tncs_semi_markov.reward_discount=0.05 --set params.tncs_semi_markov.internal_discount=0.2)
RANDOM=(--set learner.plugins.cover=random_matching)
OLD_DISCOUNTS=(--set params.tncs_semi_markov.reward_discount=0.05 --set params.tncs_semi_markov.internal_discount=0.2)
mkdir -p probes

short() {  # name scenario overrides...: 2 runs x 150 trials
    local name=$1 scenario=$2; shift 2
    $RUN run "$scenario" -o "probes/$name.h5" --force --no-progress --jobs 2 --set run.runs=2 --set run.trials=150 "$@"
}
long() {  # name scenario overrides...: the scenario's 5 runs
    local name=$1 scenario=$2; shift 2
    $RUN run "$scenario" -o "probes/$name.h5" --force --no-progress --jobs 2 "$@"
}

if [[ ${1:-short} == short ]]; then
    short first-random                $BOX "${FIRST[@]}" "${RANDOM[@]}"
    short first-random-n1000          $BOX "${FIRST[@]}" "${RANDOM[@]}" --set learner.population=1000
    short first-random-spread1-3      $BOX "${FIRST[@]}" "${RANDOM[@]}" --set 'params.rbf.spread_init=[1.0,3.0]'
    short first-random-eta05          $BOX "${FIRST[@]}" "${RANDOM[@]}" --set params.tncs_semi_markov.internal_discount=0.5
    short first-random-theta002       $BOX "${FIRST[@]}" "${RANDOM[@]}" --set params.any_positive.threshold=0.02
    short first-random-bumpchain-n1000 $BOX "${FIRST[@]}" "${RANDOM[@]}" --set params.tncs_semi_markov.bump_ends_chain=true --set learner.population=1000
    short first                       $BOX "${FIRST[@]}"
    short first-phi001                $BOX "${FIRST[@]}" --set params.tncs_semi_markov.reward_discount=0.01
    short first-phi001-eta005         $BOX "${FIRST[@]}" --set params.tncs_semi_markov.reward_discount=0.01 --set params.tncs_semi_markov.internal_discount=0.05
    short first-wheel012              $BOX "${FIRST[@]}" --set world.wheel_base=0.12
    short first-wheel012-irlog        $BOX "${FIRST[@]}" --set world.wheel_base=0.12 --set world.ir_response=log
    short first-wheel012-irlog-n1000  $BOX "${FIRST[@]}" --set world.wheel_base=0.12 --set world.ir_response=log --set learner.population=1000
    short first-spread15-3            $BOX "${FIRST[@]}" --set 'params.rbf.spread_init=[1.5,3.0]'
    short first-spread2-4             $BOX "${FIRST[@]}" --set 'params.rbf.spread_init=[2.0,4.0]'
    short first-spread025             $BOX "${FIRST[@]}" --set 'params.rbf.spread_init=[0.25,0.75]'
    short first-spread025-n1000       $BOX "${FIRST[@]}" --set 'params.rbf.spread_init=[0.25,0.75]' --set learner.population=1000
    short first-spread025-n2000       $BOX "${FIRST[@]}" --set 'params.rbf.spread_init=[0.25,0.75]' --set learner.population=2000
    short first-spread01-05-n1000     $BOX "${FIRST[@]}" --set 'params.rbf.spread_init=[0.1,0.5]' --set learner.population=1000
    short first-spread025-n1000-wheel01 $BOX "${FIRST[@]}" --set 'params.rbf.spread_init=[0.25,0.75]' --set learner.population=1000 --set world.wheel_base=0.1
    short first-spread025-n1000-wheel01-radius01 $BOX "${FIRST[@]}" --set 'params.rbf.spread_init=[0.25,0.75]' --set learner.population=1000 --set world.wheel_base=0.1 --set world.robot_radius=0.1
    short final                       $BOX
    short final-phi002-eta02          $BOX --set params.tncs_semi_markov.reward_discount=0.02 --set params.tncs_semi_markov.internal_discount=0.2
    short photo-first-random-bumpchain scenarios/phototaxis.toml "${FIRST[@]}" "${RANDOM[@]}" --set params.tncs_semi_markov.bump_ends_chain=true
    short photo-first                 scenarios/phototaxis.toml "${FIRST[@]}"
    .venv/bin/python docs/arena_numbers.py --last 25 probes/*.h5
else
    long box-first        $BOX "${FIRST[@]}"
    long box-step1        $BOX --set world.wheel_base=0.2 "${OLD_DISCOUNTS[@]}"
    long box-step2        $BOX "${OLD_DISCOUNTS[@]}"
    long photo-step2      scenarios/phototaxis.toml "${OLD_DISCOUNTS[@]}"
    long construct-step2  scenarios/phototaxis-random-construct.toml "${OLD_DISCOUNTS[@]}"
    long box-600          $BOX --set run.trials=600
    long box-tau02        $BOX --set learner.tau=0.2
    long box-beta05       $BOX --set learner.beta=0.5
    .venv/bin/python docs/arena_numbers.py probes/box-*.h5 probes/photo-step2.h5 probes/construct-step2.h5
fi
