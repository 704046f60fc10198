#!/usr/bin/env bash
# The cost of studies, measured in alternation on this machine (reproduce/bench/sweep.txt):
#   1. overhead: `ncs-des sweep --jobs 2` of a 2-point x 4-replicate study against the same
#      histories made by two `ncs-des run --jobs 2` calls, one after the other;
#   2. Dask throughput: the same study with `--dask --jobs 1` and `--dask --jobs 2`;
#   3. the machine's own ceiling for two processes: the process pool with `--jobs 1` against `--jobs 2`.
# Usage: bash reproduce/bench/sweep_bench.sh [ROUNDS] [TRIALS]   (from the repository root, after the install)
set -euo pipefail
cd "$(dirname "$0")/../.."
ROOT=$PWD
NCS=$ROOT/.venv/bin/ncs-des
ROUNDS=${1:-3}
TRIALS=${2:-6000}
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
cat > "$WORK/study.toml" <<TOML
title = "bench"
scenario = "$ROOT/scenarios/woods1.toml"
replicates = 4
[set]
"run.trials" = $TRIALS
"run.exploit_trials" = 500
[grid]
"learner.tau" = [0.05, 0.1]
TOML
seconds() { local t0=$(date +%s.%N); "$@" > /dev/null 2>&1; echo "$(date +%s.%N) - $t0" | bc; }
cd "$WORK"
echo "# $TRIALS trials per replicate, $(date -u +%F)"
echo "round  sweep_s  runs_s  sweep/runs  dask1_s  dask2_s  dask1/dask2  pool1_s  pool1/sweep"
for r in $(seq 1 "$ROUNDS"); do
    rm -rf s r d1 d2 p1; mkdir r
    sweep=$(seconds "$NCS" sweep study.toml -o s --jobs 2 --no-progress)
    runs=$(seconds bash -c "for tau in 0.05 0.1; do $NCS run $ROOT/scenarios/woods1.toml -o r/\$tau.h5 --jobs 2 --no-progress \
        --set run.trials=$TRIALS --set run.exploit_trials=500 --set learner.tau=\$tau --set run.runs=4; done")
    d1=$(seconds "$NCS" sweep study.toml -o d1 --dask --jobs 1 --no-progress)
    d2=$(seconds "$NCS" sweep study.toml -o d2 --dask --jobs 2 --no-progress)
    p1=$(seconds "$NCS" sweep study.toml -o p1 --jobs 1 --no-progress)
    printf "%5d  %7.1f  %6.1f  %10.3f  %7.1f  %7.1f  %11.3f  %7.1f  %11.3f\n" "$r" "$sweep" "$runs" "$(echo "$sweep / $runs" | bc -l)" \
        "$d1" "$d2" "$(echo "$d1 / $d2" | bc -l)" "$p1" "$(echo "$p1 / $sweep" | bc -l)"
done
