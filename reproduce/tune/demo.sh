#!/usr/bin/env bash
# The tuning demonstration of docs/results.md ("Tuning two open problems"): run from the repository root
# after the README's install command and `pip install -e '.[tune]'`.
#   bash reproduce/tune/demo.sh [OUT]      (OUT: where the studies and histories go; default tune-demo)
# Writes reproduce/tune/tune-box.txt, tune-frozenlake8x8.txt (the studies' summaries and trials),
# fresh-box.txt, fresh-frozenlake8x8.txt (best against shipped on five fresh seeds) and the figures
# docs/figures/tune-box-*.png, docs/figures/tune-frozenlake8x8-*.png.
if [[ "${1:-}" == "--help" || "${1:-}" == "-h" ]]; then sed -n 2,7p "$0"; exit 0; fi
set -euo pipefail
OUT=${1:-tune-demo}
N=.venv/bin/ncs-des
P=.venv/bin/python
mkdir -p "$OUT"
for study in box frozenlake8x8; do
  $N tune studies/tune-$study.toml -o "$OUT/$study" --jobs 2 --no-progress > /dev/null
  { echo "# .venv/bin/ncs-des tune studies/tune-$study.toml -o $OUT/$study --jobs 2"
    echo "# .venv/bin/ncs-des summary $OUT/$study; then .venv/bin/ncs-des summary $OUT/$study --csv"
    $N summary "$OUT/$study"; echo; $N summary "$OUT/$study" --csv; } > reproduce/tune/tune-$study.txt
  $N plot "$OUT/$study" -o docs/figures > /dev/null
  for f in optimisation-history importances; do mv "docs/figures/$study-$f.png" "docs/figures/tune-$study-$f.png"; done
done
$P reproduce/tune/fresh_seeds.py "$OUT/box" scenarios/phototaxis-obstacle.toml "$OUT/box-fresh" > reproduce/tune/fresh-box.txt
$P reproduce/tune/fresh_seeds.py "$OUT/frozenlake8x8" scenarios/frozenlake8x8.toml "$OUT/frozenlake8x8-fresh" \
  > reproduce/tune/fresh-frozenlake8x8.txt
