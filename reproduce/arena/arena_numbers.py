"""Print the numbers docs/results.md quotes for robot-arena histories.

    .venv/bin/python reproduce/arena/arena_numbers.py phototaxis.h5 phototaxis-obstacle.h5 ...
    .venv/bin/python reproduce/arena/arena_numbers.py --last 25 probes/*.h5   # one line per file (the probes)
    .venv/bin/python reproduce/arena/arena_numbers.py --check HISTORY.h5 ...  # issue 12's criteria, each marked met or not
"""  # noqa: E501 - the usage lines, printed by --help as they stand, keep one command a line

import argparse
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
    for name in ("reached", "bumps", "timeouts", "drops", "actions", "covers", "mean_match_size"):
        v = an.trials(path, name)
        print(f"{name} per trial, mean over runs, blocks:",
              " ".join(f"{np.nanmean(v[:, i:i + BLOCK]):.2f}" for i in blocks))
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


def check(path: str) -> None:
    """Issue 12's criteria on one history: with the box, the share reaching the
    goal and the block means after trial 100; without it, the block means after
    trial 150, their rise block to block, each run's last 50 against its first
    50, and the mean mu's peak against its seed."""
    t, optimum = an.trials(path, "time_to_goal"), an.arena_summary(path)["optimal_time"]
    scenario = an.resolved_scenario(path)
    box = scenario["world"].get("box", False)
    start = 100 if box else 150
    means = [np.nanmean(t[:, i:i + BLOCK]) for i in range(0, t.shape[1], BLOCK)]
    late = means[start // BLOCK:]
    mark = {True: "met", False: "NOT met"}
    print(f"{path}: optimum {optimum:.1f} s; block means " + " ".join(f"{m:.1f}" for m in means))
    print(f"  blocks after trial {start} within 1.5 x the optimum: max {max(late) / optimum:.2f} x, "
          f"{mark[max(late) <= 1.5 * optimum]}")
    if box:
        reached = np.nanmean(an.trials(path, "reached")[:, start:])
        print(f"  reached the goal after trial {start}: {reached:.1%}, {mark[reached >= 0.99]}")
        return
    rise = max(b / a for a, b in zip(means[start // BLOCK - 1:], late, strict=False))
    print(f"  largest rise of a block after trial {start} over the one before: {rise - 1:+.0%}, {mark[rise <= 1.2]}")
    first, last = np.nanmean(t[:, :BLOCK], axis=1), np.nanmean(t[:, -BLOCK:], axis=1)
    print("  per run, first 50 -> last 50: " + ", ".join(f"{a:.1f} -> {b:.1f}" for a,
                                                         b in zip(first, last, strict=True))
          + f", {mark[bool(np.all(last < first))]}")
    mu = an.mean_over_runs(an.trials(path, "mean_mu"))
    seed = np.mean(scenario["learner"]["mu_init"])
    print(f"  mean mu: seed {seed:.4f}, peak {np.nanmax(mu):.4f} ({np.nanmax(mu) / seed:.1f} x), "
          f"{mark[np.nanmax(mu) <= 2 * seed]}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--check", action="store_true", help="mark each criterion met or not")
    ap.add_argument("--last", type=int, metavar="N", help="one line per file over its last N trials (the probes)")
    ap.add_argument("histories", nargs="*", metavar="HISTORY.h5")
    ap.parse_args()  # --help and usage errors; the line itself is read as before
    args = sys.argv[1:]
    if args[:1] == ["--check"]:
        for p in args[1:]:
            check(p)
    elif args[:1] == ["--last"]:
        for p in args[2:]:
            probe_line(p, int(args[1]))
    else:
        for p in args:
            report(p)
