"""Print the numbers of docs/beyond.md (issue 14), from histories:

    .venv/bin/python reproduce/beyond/beyond_numbers.py maze NAME=FILE.h5 ...      # Woods1: exploit, learning, [M], hidden
    .venv/bin/python reproduce/beyond/beyond_numbers.py arena NAME=FILE.h5 ...     # T-NCS: convergence, goals, late times
    .venv/bin/python reproduce/beyond/beyond_numbers.py early NAME=FILE.h5 ...     # Woods1, Fig. 6's first 1,000 trials
    .venv/bin/python reproduce/beyond/beyond_numbers.py turns NAME=FILE.h5 ...     # the arena with turn = "controlled"

maze: per history the mean steps to food over the exploit trials (per run, and the mean of the runs),
the 50-trial moving average at the last learning trial, the mean [M] size over the last 1,000 learning
trials and the mean connected hidden nodes after the last trial.

arena: per history, per run, the first trial after which the 50-trial trailing median of the time to
goal stays within 1.3x the scripted optimum (None: it never settles; the 50-trial median cannot say less
than 49), and the first trial at which the 10-trial trailing median is within it (as Fig. 6's first trial
with a moving average of 5 steps); the share of trials reaching the
goal in each 50-trial block (the mean of the runs); the mean time to goal over the last 50 trials; the
mean and median time to goal of each 50-trial block over all runs; and the bumps and time-outs per trial
over the last 50 trials, per run.

turns: the mean turn sharpness (trials/turn_sharpness) per 50-trial block, and per run over the last 50.

early (Fig. 6): per history the first trial whose 50-trial moving average of steps is at most 5, on the
mean curve of the runs and per run (None: never), the median of the runs that get there, the mean curve
at trials 100, 250, 500 and 999, and the mean [M] size over trials 900-999.  Every history after the
first is also compared with the first: the one-sided p-value of the exact rank-sum (Mann-Whitney) test
that its per-run trials are smaller (a run that never gets there ranks above every run that does).
"""  # noqa: E501 - the usage lines, printed by --help as they stand, keep one command a line

import argparse
import itertools
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "woods1"))
from results_numbers import first_at_most  # noqa: E402  (reproduce/woods1/results_numbers.py)

from ncs_des import analysis as an


def maze(name: str, path: str) -> None:
    steps, exploit = an.trials(path, "steps"), an.trials(path, "exploit") > 0
    per_run = [float(s[e].mean()) for s, e in zip(steps, exploit, strict=False)]
    learning = np.argmax(exploit[0]) if exploit[0].any() else steps.shape[1]
    ma = an.moving_average(steps[:, :learning], 50)[:, -1]
    match = an.trials(path, "mean_match_size")[:, learning - 1000 : learning].mean()
    hidden = an.trials(path, "mean_hidden")[:, -1].mean()
    print(f"{name}: exploit steps {np.mean(per_run):.2f} (per run {min(per_run):.2f}-{max(per_run):.2f}); "
          f"learning MA50 at trial {learning - 1} {ma.mean():.2f}; mean [M] (last 1,000 learning trials) {match:.1f}; "
          f"mean hidden at the end {hidden:.2f}")  # fmt: skip


def rank_sum_p(x, y) -> float:
    """Exact one-sided p-value that ``x`` is stochastically smaller than ``y``: the share of the ways of
    choosing len(x) of the pooled values whose rank sum (midranks, for ties) is at most x's."""
    pooled = np.array([*x, *y], dtype=np.float64)
    order = pooled.argsort(kind="stable")
    ranks = np.empty(len(pooled))
    ranks[order] = np.arange(1, len(pooled) + 1)
    for v in np.unique(pooled):  # midranks
        ranks[pooled == v] = ranks[pooled == v].mean()
    sums = np.array([ranks[list(c)].sum() for c in itertools.combinations(range(len(pooled)), len(x))])
    return float((sums <= ranks[: len(x)].sum() + 1e-9).mean())


def turns(name: str, path: str) -> None:
    u = an.trials(path, "turn_sharpness")
    blocks = [float(np.nanmean(u[:, b : b + 50])) for b in range(0, u.shape[1], 50)]
    print(f"{name}: mean turn sharpness per 50-trial block {np.round(blocks, 3).tolist()}; "
          f"over the last 50 trials, per run {np.round(np.nanmean(u[:, -50:], axis=1), 3).tolist()}")  # fmt: skip


def early(name: str, path: str, baseline=None) -> list:
    per_run, ma = an.run_mean_moving_average(path, "steps", 50)
    when = [first_at_most(r) for r in per_run]
    reached = [w for w in when if w is not None]
    match = an.mean_over_runs(an.trials(path, "mean_match_size"))
    versus = ""
    if baseline is not None:
        ranked = [np.inf if w is None else w for w in when], [np.inf if w is None else w for w in baseline]
        versus = f"; sooner than the first history: one-sided rank-sum p = {rank_sum_p(*ranked):.3f}"
    print(f"{name}: first trial with moving average <= 5: mean curve {first_at_most(ma)}; per run {when} "
          f"(median {np.median(reached) if reached else None}, {len(reached)} runs); moving average at trial "
          f"{', '.join(f'{t}: {ma[t]:.2f}' for t in (100, 250, 500, 999))}; "
          f"mean [M] over trials 900-999 {np.nanmean(match[900:1000]):.0f}; "
          "covering events over trials 0-999, mean of the runs "
          f"{an.trials(path, 'covers')[:, :1000].sum(axis=1).mean():.0f}"
          f"{versus}")  # fmt: skip
    return when


def settled(times: np.ndarray, optimum: float, factor: float = 1.3, window: int = 50):
    """The first trial from which the trailing ``window``-trial median stays within ``factor`` x ``optimum``."""
    medians = np.array([np.median(times[max(0, t - window + 1) : t + 1]) for t in range(window - 1, len(times))])
    ok = medians <= factor * optimum
    if not ok[-1]:
        return None
    bad = np.flatnonzero(~ok)
    return int((bad[-1] + 1 if len(bad) else 0) + window - 1)


def reaches(times: np.ndarray, optimum: float, factor: float = 1.3, window: int = 10):
    """The first trial at which the trailing ``window``-trial median is within ``factor`` x ``optimum``."""
    for t in range(window - 1, len(times)):
        if np.median(times[t - window + 1 : t + 1]) <= factor * optimum:
            return t
    return None


def arena(name: str, path: str) -> None:
    times, reached = an.trials(path, "time_to_goal"), an.trials(path, "reached")
    with an.opened(path) as f:
        optimum = float(f.attrs["optimal_time"])
    when = [settled(t[np.isfinite(t)], optimum) for t in times]
    first10 = [reaches(t[np.isfinite(t)], optimum) for t in times]
    blocks = np.nanmean(reached.reshape(reached.shape[0], -1, 50), axis=(0, 2))
    late = np.nanmean(times[:, -50:], axis=1)
    per_block = times.reshape(times.shape[0], -1, 50)
    means = np.nanmean(per_block, axis=(0, 2))
    medians = np.nanmedian(per_block.transpose(1, 0, 2).reshape(per_block.shape[1], -1), axis=1)
    bumps, timeouts = (an.trials(path, k)[:, -50:].mean(axis=1) for k in ("bumps", "timeouts"))
    print(f"{name}: settles within 1.3x {optimum:.2f} s (50-trial median) after trial {when}; "
          f"the 10-trial median first within it at trial {first10}; "
          f"share reaching the goal per 50 trials {np.round(blocks, 3).tolist()}; "
          f"mean time over the last 50 trials {np.round(late, 1).tolist()} s (mean {late.mean():.1f}); "
          f"per 50-trial block, mean {np.round(means, 1).tolist()} s and median {np.round(medians, 1).tolist()} s; "
          f"per trial over the last 50 trials, per run: bumps {np.round(bumps, 2).tolist()}, time-outs "
          f"{np.round(timeouts, 2).tolist()}")  # fmt: skip


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("kind", choices=["maze", "arena", "early", "turns"])
    ap.add_argument("pairs", nargs="*", metavar="NAME=FILE.h5")
    args = ap.parse_args()
    kind, pairs = args.kind, args.pairs
    first = None
    for pair in pairs:
        name, _, path = pair.partition("=")
        if kind == "early":
            when = early(name, path, first)
            first = when if first is None else first
        else:
            {"maze": maze, "arena": arena, "turns": turns}[kind](name, path)
