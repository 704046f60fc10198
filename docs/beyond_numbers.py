"""Print the numbers of docs/results.md, "Beyond the paper" (issue 14), from histories:

    .venv/bin/python docs/beyond_numbers.py maze NAME=FILE.h5 ...      # Woods1: exploit, learning, [M], hidden
    .venv/bin/python docs/beyond_numbers.py arena NAME=FILE.h5 ...     # T-NCS: convergence, goals, late times

maze: per history the mean steps to food over the exploit trials (per run, and the mean of the runs),
the 50-trial moving average at the last learning trial, the mean [M] size over the last 1,000 learning
trials and the mean connected hidden nodes after the last trial.

arena: per history, per run, the first trial after which the 50-trial trailing median of the time to
goal stays within 1.3x the scripted optimum (None: it never settles); the share of trials reaching the
goal in each 50-trial block (the mean of the runs); the mean time to goal over the last 50 trials; and the
mean and median time to goal of each 50-trial block over all runs.
"""

import sys

import numpy as np

from ncs_des import analysis as an


def maze(name: str, path: str) -> None:
    steps, exploit = an.trials(path, "steps"), an.trials(path, "exploit") > 0
    per_run = [float(s[e].mean()) for s, e in zip(steps, exploit)]
    learning = np.argmax(exploit[0]) if exploit[0].any() else steps.shape[1]
    ma = an.moving_average(steps[:, :learning], 50)[:, -1]
    match = an.trials(path, "mean_match_size")[:, learning - 1000 : learning].mean()
    hidden = an.trials(path, "mean_hidden")[:, -1].mean()
    print(f"{name}: exploit steps {np.mean(per_run):.2f} (per run {min(per_run):.2f}-{max(per_run):.2f}); "
          f"learning MA50 at trial {learning - 1} {ma.mean():.2f}; mean [M] (last 1,000 learning trials) {match:.1f}; "
          f"mean hidden at the end {hidden:.2f}")  # fmt: skip


def settled(times: np.ndarray, optimum: float, factor: float = 1.3, window: int = 50):
    """The first trial from which the trailing ``window``-trial median stays within ``factor`` x ``optimum``."""
    medians = np.array([np.median(times[max(0, t - window + 1) : t + 1]) for t in range(window - 1, len(times))])
    ok = medians <= factor * optimum
    if not ok[-1]:
        return None
    bad = np.flatnonzero(~ok)
    return int((bad[-1] + 1 if len(bad) else 0) + window - 1)


def arena(name: str, path: str) -> None:
    times, reached = an.trials(path, "time_to_goal"), an.trials(path, "reached")
    with an.opened(path) as f:
        optimum = float(f.attrs["optimal_time"])
    when = [settled(t[np.isfinite(t)], optimum) for t in times]
    blocks = np.nanmean(reached.reshape(reached.shape[0], -1, 50), axis=(0, 2))
    late = np.nanmean(times[:, -50:], axis=1)
    per_block = times.reshape(times.shape[0], -1, 50)
    means = np.nanmean(per_block, axis=(0, 2))
    medians = np.nanmedian(per_block.transpose(1, 0, 2).reshape(per_block.shape[1], -1), axis=1)
    print(f"{name}: settles within 1.3x {optimum:.2f} s (50-trial median) after trial {when}; "
          f"share reaching the goal per 50 trials {np.round(blocks, 3).tolist()}; "
          f"mean time over the last 50 trials {np.round(late, 1).tolist()} s (mean {late.mean():.1f}); "
          f"per 50-trial block, mean {np.round(means, 1).tolist()} s and median {np.round(medians, 1).tolist()} s")  # fmt: skip


if __name__ == "__main__":
    kind, pairs = sys.argv[1], sys.argv[2:]
    for pair in pairs:
        name, _, path = pair.partition("=")
        (maze if kind == "maze" else arena)(name, path)
