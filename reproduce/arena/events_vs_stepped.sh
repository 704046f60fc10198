#!/usr/bin/env bash
# The four robot figures, 20 runs a side, in the event arena and the stepped one, into OUTDIR/{stepped,events}/,
# then the comparison (events_vs_stepped.py).  The stepped side runs with --set world.physics=stepped, which is the
# arena of the commit before the event arena bit for bit (reproduce/checks/events-bit-identity.txt); the numbers in
# reproduce/arena/events-vs-stepped.txt took the stepped side from that commit (5b58dc1) itself, in its own checkout.
# Usage: reproduce/arena/events_vs_stepped.sh OUTDIR   (about 1.5 CPU hours a side on this machine)
set -euo pipefail
out=$1; mkdir -p "$out/stepped" "$out/events"
for s in phototaxis phototaxis-obstacle phototaxis-random-construct phototaxis-swap; do
  .venv/bin/ncs-des run "scenarios/$s.toml" -o "$out/stepped/$s.h5" --runs 20 --jobs 1 --no-progress --set world.physics=stepped
  .venv/bin/ncs-des run "scenarios/$s.toml" -o "$out/events/$s.h5" --runs 20 --jobs 1 --no-progress
done
.venv/bin/python reproduce/arena/events_vs_stepped.py "$out/stepped" "$out/events"
