#!/usr/bin/env bash
# Run every shipped scenario at its own settings, 10 runs or more (--runs 10 where it has fewer),
# in checkout $1 and in checkout $2 (each with its own scenario files and .venv), one scenario of
# each in turn, into $3/a and $3/b; then `ncs-des compare` each pair on its headline metric
# (exploit_steps in a maze or a gym world, learning_steps_ma50 in a maze without an exploit phase,
# time_last in the arena), appended to $3/compare.txt.
# A change to the arithmetic's order (not its operations) must leave every headline metric within
# noise: the rank-sum test's p > 0.05.  Robot-link scenarios are left out.  Names after the third
# argument: only those scenarios (e.g. woods1 woods1-accuracy).
# Usage: within_noise.sh OLD_CHECKOUT NEW_CHECKOUT OUTDIR [NAME ...]
set -euo pipefail
old=$(cd "$1" && pwd); new=$(cd "$2" && pwd); mkdir -p "$3/a" "$3/b"; out=$(cd "$3" && pwd)
shift 3
names=("$@")
if [ ${#names[@]} -eq 0 ]; then
  for s in "$new"/scenarios/*.toml; do names+=("$(basename "$s" .toml)"); done
fi
for name in "${names[@]}"; do
  case "$name" in *-robot) continue ;; esac
  runs=$(sed -n 's/^runs *= *\([0-9]*\).*/\1/p' "$new/scenarios/$name.toml")
  set=(); [ "${runs:-1}" -lt 10 ] && set=(--runs 10)
  for side in a b; do
    repo=$old; [ "$side" = b ] && repo=$new
    (cd "$repo" && .venv/bin/ncs-des run "scenarios/$name.toml" -o "$out/$side/$name.h5" --force --jobs 2 \
       --no-progress "${set[@]}" > "$out/$side/$name.txt")
  done
  metric=()  # a maze without an exploit phase has no exploit_steps: its learning curve's end instead
  if grep -q '^exploit_trials *= *0' "$new/scenarios/$name.toml" && ! grep -q '^kind *= *"arena"' "$new/scenarios/$name.toml"; then
    metric=(--metric learning_steps_ma50)
  fi
  { echo "## $name"; "$new/.venv/bin/ncs-des" compare "$out/a/$name.h5" "$out/b/$name.h5" "${metric[@]}"; } \
    >> "$out/compare.txt" 2>&1
done
