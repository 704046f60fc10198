#!/usr/bin/env bash
# Write reproduce/beyond/beyond-numbers.txt (docs/beyond.md) from the
# histories its commands make, all in folder $1 under the names used there:
#   woods1.h5 woods1-constructivism.h5 woods1-accuracy/ phototaxis.h5
#   phototaxis-obstacle.h5 tncs-traces/ tncs-traces-lambda/ woods1-rbf.h5
#   woods1-rbf-gradient/ tncs-rbf-gradient/ phototaxis-continuous.h5
# The two lines on the first, inflating traces formulation are kept from the
# file as it is: that code was never committed (reproduce/beyond/NOTES.md says so).
# Usage: bash reproduce/beyond/beyond_numbers.sh DIR   (from the checkout)
set -euo pipefail
d=$1
out=reproduce/beyond/beyond-numbers.txt
py=.venv/bin/python
kept=$(grep -A2 '^# the first traces formulation' "$out" || true)
{
  echo "# maze: accuracy-based NCS against the ZCS-style NCS"
  $py reproduce/beyond/beyond_numbers.py maze zcs="$d/woods1.h5" zcs-constructivism="$d/woods1-constructivism.h5" \
    accuracy="$d/woods1-accuracy/point-000.h5" accuracy-constructivism="$d/woods1-accuracy/point-001.h5"
  echo "# arena: eligibility traces (lambda 0.5) against T-NCS, phototaxis and the box task"
  $py reproduce/beyond/beyond_numbers.py arena phototaxis="$d/phototaxis.h5" phototaxis-traces="$d/tncs-traces/point-000.h5" \
    box="$d/phototaxis-obstacle.h5" box-traces="$d/tncs-traces/point-001.h5"
  echo "# arena: the trace decay lambda, phototaxis"
  $py reproduce/beyond/beyond_numbers.py arena lambda-0.25="$d/tncs-traces-lambda/point-000.h5" \
    lambda-0.75="$d/tncs-traces-lambda/point-001.h5" lambda-0.9="$d/tncs-traces-lambda/point-002.h5"
  echo "# early: gradient-descent RBF rules against plain RBF, Woods1 (points: rate 0.03, 0.1, 0.3 x weights only, also centres and spreads)"
  $py reproduce/beyond/beyond_numbers.py early rbf="$d/woods1-rbf.h5" $(for i in 0 1 2 3 4 5; do echo "point-00$i=$d/woods1-rbf-gradient/point-00$i.h5"; done)
  echo "# arena: gradient-descent RBF rules, phototaxis (points: rate 0.03, 0.1 x weights only, also centres and spreads)"
  $py reproduce/beyond/beyond_numbers.py arena $(for i in 0 1 2 3; do echo "point-00$i=$d/tncs-rbf-gradient/point-00$i.h5"; done)
  echo "# arena and turns: continuous-valued actions (a turn rate from the rules), phototaxis"
  $py reproduce/beyond/beyond_numbers.py arena continuous="$d/phototaxis-continuous.h5"
  $py reproduce/beyond/beyond_numbers.py turns continuous="$d/phototaxis-continuous.h5"
  if [ -n "$kept" ]; then echo "$kept"; fi
} > "$out.new"
mv "$out.new" "$out"
