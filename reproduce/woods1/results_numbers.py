"""Print the numbers behind docs/results.md from history files.

    .venv/bin/python reproduce/woods1/results_numbers.py woods1.h5 [more.h5 ...]

For each history: the summary (``ncs-des summary``), the run-mean 50-trial
moving average of steps at checkpoints, the exploit-phase mean per run, the
random-walk level of the first 50 trials, and each change's response.
"""

import argparse

import numpy as np

from ncs_des import analysis as an

CHECKPOINTS = (50, 500, 1000, 2000, 5000, 10000, 15000, 20000, 27999)
EARLY = (0, 100, 250, 500, 999)  # Fig. 6 covers the first 1,000 trials


def first_at_most(curve, limit=5.0, start=49):
    """First trial (from the first full 50-trial window) whose moving average is <= limit."""
    hits = np.flatnonzero(curve[start:] <= limit)
    return int(hits[0]) + start if len(hits) else None


def at(curve, points, fmt=".3f"):
    return ", ".join(f"{t}: {curve[t]:{fmt}}" for t in points if t < len(curve))


def report(path: str) -> None:
    s = an.summary(path)
    steps = an.trials(path, "steps")
    exploit = an.trials(path, "exploit")
    _, ma = an.run_mean_moving_average(path, "steps", 50)
    mu = an.mean_over_runs(an.trials(path, "mean_mu"))
    print(f"## {path}")
    print(an.format_summary(s))
    print("moving average (50) of steps, mean of runs, at trial:",
          ", ".join(f"{t}: {ma[t]:.2f}" for t in CHECKPOINTS if t < len(ma)))
    print("mean mu at trial:", ", ".join(f"{t}: {mu[t]:.4f}" for t in CHECKPOINTS if t < len(mu)))
    per_run = [float(np.nanmean(r[e == 1])) for r, e in zip(steps, exploit, strict=False) if (e == 1).any()]
    if per_run:
        print(f"exploit phase per run: {', '.join(f'{v:.3f}' for v in per_run)} "
              f"(min {min(per_run):.3f}, max {max(per_run):.3f}, longest trial {int(np.nanmax(steps[exploit == 1]))})")
    print(f"first 50 trials, mean steps: {np.nanmean(steps[:, :50]):.1f}")
    per_run_ma, _ = an.run_mean_moving_average(path, "steps", 50)
    print(f"first trial with moving average <= 5: mean curve {first_at_most(ma)}; "
          f"per run {[first_at_most(r) for r in per_run_ma]}")
    match = an.mean_over_runs(an.trials(path, "mean_match_size"))
    print(f"mean [M] size at trial: {at(match, EARLY, '.0f')}; mean over trials 900-999: "
          f"{np.nanmean(match[900:1000]):.0f}")
    for name in ("mean_hidden", "mean_psi", "mean_omega"):
        curve = an.mean_over_runs(an.trials(path, name))
        print(f"{name} at trial: {at(curve, (0,) + CHECKPOINTS + (29999,))}")
    try:
        dist = np.nansum(an.hidden_distribution(path)[:, -1], axis=0)
        print(f"share of rules with 0..H hidden nodes after the last trial: {np.round(dist / dist.sum(), 3).tolist()}")
    except Exception:  # noqa: BLE001 - histories written before hidden_counts existed
        pass
    print()


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("histories", nargs="*", metavar="HISTORY.h5")
    for p in ap.parse_args().histories:
        report(p)
