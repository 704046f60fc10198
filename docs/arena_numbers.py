"""Print the numbers docs/results.md quotes for robot-arena histories.

    .venv/bin/python docs/arena_numbers.py phototaxis.h5 phototaxis-obstacle.h5 ...
    .venv/bin/python docs/arena_numbers.py --last 25 probes/*.h5   # one line per file (the probes)
"""

import sys

import numpy as np

from ncs_des import analysis as an

BLOCK = 50


def report(path: str) -> None:
    print(f"## {path}")
    print(an.format_summary(an.summary(path)))
    t = an.trials(path, "time_to_goal")
    n = t.shape[1]
    blocks = range(0, n, BLOCK)
    print(f"time to goal, median over runs and {BLOCK}-trial blocks:",
          " ".join(f"{i}-{min(i + BLOCK, n) - 1}: {np.nanmedian(t[:, i:i + BLOCK]):.1f}" for i in blocks))
    print(f"time to goal, mean over runs and {BLOCK}-trial blocks:",
          " ".join(f"{i}-{min(i + BLOCK, n) - 1}: {np.nanmean(t[:, i:i + BLOCK]):.1f}" for i in blocks))
    last = t[:, -BLOCK:]
    print(f"last {BLOCK} trials per run: median", " ".join(f"{np.nanmedian(r):.1f}" for r in last),
          "| mean", " ".join(f"{np.nanmean(r):.1f}" for r in last))
    for name in ("bumps", "timeouts", "drops", "actions", "mean_match_size"):
        v = an.trials(path, name)
        print(f"{name} per trial, mean over runs, blocks:", " ".join(f"{np.nanmean(v[:, i:i + BLOCK]):.2f}" for i in blocks))
    for name in ("mean_hidden", "mean_mu", "mean_psi", "mean_omega"):
        v = an.mean_over_runs(an.trials(path, name))
        points = [0, 50, 100, 150, 200, 250, 300, 349, 350, 400, 450, 500, 600, n - 1]
        print(f"{name} at trial:", ", ".join(f"{p}: {v[p]:.4f}" for p in sorted(set(points)) if p < n))
    print()


def probe_line(path: str, last: int) -> None:
    """Median over runs and the last ``last`` trials of the time to goal, and bumps per trial."""
    t, b = an.trials(path, "time_to_goal"), an.trials(path, "bumps")
    print(f"{path}: median time to goal over the last {last} trials {np.nanmedian(t[:, -last:]):.1f} s, "
          f"bumps per trial {np.nanmean(b[:, -last:]):.1f}")


if __name__ == "__main__":
    args = sys.argv[1:]
    if args[:1] == ["--last"]:
        for p in args[2:]:
            probe_line(p, int(args[1]))
    else:
        for p in args:
            report(p)
