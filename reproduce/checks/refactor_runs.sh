#!/usr/bin/env bash
# Run every shipped scenario of checkout $1 with short settings into folder $2,
# each checkout with its own scenario files and its own .venv.  With two
# checkouts (e.g. `git worktree add ../before HEAD~1`, then its README install
# command), compare the two folders with compare_histories.py: a refactor must
# leave every per-run dataset bit for bit as it was.  Scenarios over the robot
# link (*-robot.toml) are left out: they run on a robot's clock.
# ARENA_SET: extra --set arguments for the arena scenarios (phototaxis*), e.g.
# ARENA_SET="--set world.physics=stepped" to hold a checkout with the event arena to the stepped arena's
# arithmetic (a checkout before the event arena has no such key: leave it unset there).
# Usage: [ARENA_SET=...] refactor_runs.sh CHECKOUT OUTDIR
set -euo pipefail
repo=$(cd "$1" && pwd); mkdir -p "$2"; out=$(cd "$2" && pwd)
ncs="$repo/.venv/bin/ncs-des"
cd "$repo"  # replicate processes of checkouts before 2026-12-17 import ncs_des from their working directory
for s in "$repo"/scenarios/*.toml; do
  name=$(basename "$s" .toml)
  case "$name" in
    *-robot) continue ;;  # a run over the robot link: wall-clock time, not reproducible bit for bit
    woods1-rbf|woods1-mlp) set=(--set run.trials=600) ;;
    woods1-nonstationary*) set=(--set run.trials=3000 --set run.exploit_trials=500 --set changes.0.at_trial=1500 --set record.snapshot_every=1000) ;;
    woods1*) set=(--set run.trials=3000 --set run.exploit_trials=500 --set record.snapshot_every=1000) ;;
    phototaxis-box-appears) continue ;;  # a change at a simulated time: the event arena only, new with it
    phototaxis-swap) set=(--set run.trials=40 --set changes.0.at_trial=20 --set record.snapshot_every=20 --set record.trajectory_every=10 ${ARENA_SET:-}) ;;
    phototaxis*) set=(--set run.trials=40 --set record.snapshot_every=20 --set record.trajectory_every=10 ${ARENA_SET:-}) ;;
  esac
  "$ncs" run "$s" -o "$out/$name.h5" --force --runs 2 --jobs 2 --no-progress "${set[@]}" > "$out/$name.txt"
done
