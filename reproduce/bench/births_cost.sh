#!/usr/bin/env bash
# The birth log's cost: whole `ncs-des run`s of a scenario with record.births on
# and off, alternating, ROUNDS times (one run, one job each); prints the wall
# seconds, the CPU seconds (user + system, which other load on the machine
# disturbs less) and the packed file's size of each, then the median ratios on/off.
# Usage: ROUNDS=5 reproduce/bench/births_cost.sh SCENARIO [--set KEY=VALUE ...]
set -euo pipefail
scenario=$1; shift
out=$(mktemp -d)
ncs=.venv/bin/ncs-des
for i in $(seq 1 "${ROUNDS:-5}"); do
  for births in true false; do
    t0=$(date +%s.%N)
    /usr/bin/time -f "%U %S" -o "$out/cpu" "$ncs" run "$scenario" -o "$out/$births.h5" --force --runs 1 --jobs 1 --no-progress --set record.births=$births "$@" > /dev/null
    t1=$(date +%s.%N)
    cpu=$(awk '{print $1 + $2}' "$out/cpu")
    echo "births=$births round $i: $(echo "$t1 - $t0" | bc) s, cpu $cpu s, $(stat -c %s "$out/$births.h5") bytes"
  done
done | tee "$out/log"
python3 - "$out/log" <<'PY'
import re, statistics, sys
rows = [re.match(r"births=(\w+) round (\d+): ([\d.]+) s, cpu ([\d.]+) s", line).groups() for line in open(sys.argv[1])]
for what, k in (("wall", 2), ("cpu", 3)):
    on = {r[1]: float(r[k]) for r in rows if r[0] == "true"}
    off = {r[1]: float(r[k]) for r in rows if r[0] == "false"}
    ratios = [on[r] / off[r] for r in on]
    print(f"{what} on/off per round:", ", ".join(f"{x:.3f}" for x in ratios), f"; median {statistics.median(ratios):.3f}")
PY
rm -rf "$out"
