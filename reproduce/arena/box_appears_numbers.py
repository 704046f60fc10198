"""What the box appearing at a simulated time does to each run (scenarios/phototaxis-box-appears.toml).

For each run: the trial and simulated time the change fired (runs/<i>/changes_fired), the time
it fired into that trial, and the mean time to goal and bumps per trial over the 20 trials before
it, the trial it fired in, the 20 trials after, and the rest of the run; then the medians over runs.

Usage: .venv/bin/python reproduce/arena/box_appears_numbers.py HISTORY.h5
"""

from __future__ import annotations

import argparse

import numpy as np

from ncs_des import analysis as an

WINDOW = 20


def main(path: str) -> None:
    t = an.trials(path, "time_to_goal")
    bumps = an.trials(path, "bumps")
    starts = an.trials(path, "start_time") * an.tick_seconds(path)
    rows = []
    print(f"{path}: {t.shape[0]} runs x {t.shape[1]} trials; time to goal (s) and bumps per trial, run means")
    print("run  trial  at (s)    into it (s)  before: time bumps | its trial: time bumps | after 20: time bumps"
          " | the rest: time bumps")
    for run in range(t.shape[0]):
        fired = an.changes_fired(path, run)
        if not len(fired["trial"]):
            print(f"{run:3d}  the change did not fire")
            continue
        k, at = int(fired["trial"][0]), float(fired["time"][0])
        spans = [(k - WINDOW, k), (k, k + 1), (k + 1, k + 1 + WINDOW), (k + 1 + WINDOW, t.shape[1])]
        means = [(np.nanmean(t[run, a:b]), np.nanmean(bumps[run, a:b])) for a, b in spans]
        rows.append([v for pair in means for v in pair])
        print(f"{run:3d}  {k:5d}  {at:8.1f}  {at - starts[run, k]:10.2f}   "
              + " | ".join(f"{m:6.1f} {b:5.2f}" for m, b in means))
    if rows:
        med = np.nanmedian(np.array(rows), axis=0)
        print("median over runs:                 "
              + " | ".join(f"{med[2 * i]:6.1f} {med[2 * i + 1]:5.2f}" for i in range(4)))


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("history", metavar="HISTORY.h5", help="the history of scenarios/phototaxis-box-appears.toml")
    args = ap.parse_args()
    main(args.history)
