"""Print the numbers docs/results.md quotes in "Where the box task's slow
trials go" (issue 12), from histories whose every action was logged:

    .venv/bin/ncs-des run scenarios/phototaxis-obstacle.toml -o box-r1.h5 --runs 1 --set record.actions_every=1
    .venv/bin/ncs-des run scenarios/phototaxis.toml -o photo.h5 --set record.actions_every=1
    .venv/bin/python reproduce/arena/diagnosis_numbers.py box-r1.h5 photo.h5 [MORE_BOX.h5 ...]

Histories given after the two (box task ones, with or without the log) get
the slow trials' share of the time and their bumps, where every slow trial
was logged what fills them, and how often covering fires in them.
"""

import argparse

import numpy as np

from ncs_des import analysis as an
from ncs_des.analysis.slow import slow_trials

FIGURES = ("time_s", "bump_s", "timeout_s", "drop_s", "circling_s", "revisit_s")


def slow_share(path: str, factor: float, after: int) -> None:
    """The share of the time after trial ``after`` in trials over ``factor`` x the optimum, and what fills them."""
    times = an.trials(path, "time_to_goal")
    totals, n, bumps, logged = dict.fromkeys(FIGURES, 0.0), 0, 0, 0
    for run in an.run_indices(path):
        found = slow_trials(path, run, factor)
        for row in found["rows"]:
            cells = dict(zip(found["columns"], row, strict=False))
            if cells["trial"] >= after:
                n += 1
                bumps += cells["bumps"]
                logged += not np.isnan(cells["bump_s"])
                for k in FIGURES:
                    totals[k] += cells[k]
    late = np.nansum(times[:, after:])
    print(f"{path}: trials >= {after} over {factor} x the optimum: {n} of {np.isfinite(times[:, after:]).sum()}, "
          f"{totals['time_s']:.0f} of {late:.0f} s ({totals['time_s'] / late:.1%}); "
          f"{bumps / max(n, 1):.1f} bumps a trial")
    if logged == n:
        print("  of their time:", ", ".join(f"{k} {totals[k] / totals['time_s']:.1%}" for k in FIGURES[1:]))


def logs_after(path: str, after: int):
    """The action log of every logged trial from trial ``after`` on, run by run."""
    for run in an.run_indices(path):
        for trial in an.logged_trials(path, run, "action_logs"):
            if trial >= after:
                yield an.action_log(path, run, trial)


def after_bumps(path: str, after: int) -> None:
    """What follows a bump: the next action, and how often it bumps too; [M] and [A] sizes."""
    nxt, again, n, sizes_m, sizes_a = np.zeros(3), 0, 0, [], []
    for log in logs_after(path, after):
        cause = log["cause"]
        for i in np.flatnonzero(cause[:-1] == "bump"):
            n += 1
            again += cause[i + 1] == "bump"
            nxt[log["action"][i + 1]] += 1
        sizes_m.append(log["match_size"])
        sizes_a.append(log["action_set_size"])
    m, a = np.concatenate(sizes_m), np.concatenate(sizes_a)
    print(f"{path}: {n} bumps after trial {after}; next action forward/left/right "
          + "/".join(f"{v:.0%}" for v in nxt / nxt.sum()) + f"; bumps again at once {again / n:.0%}")
    print(f"  median |[M]| {np.median(m):.0f}, median |[A]| {np.median(a):.0f}, |[A]| = 1 in "
          f"{np.mean(a == 1):.0%} of actions")


def timeouts(path: str, after: int, factor: float) -> None:
    """Which actions time out, whether after a bump, and in fast or slow trials."""
    times, optimum = an.trials(path, "time_to_goal"), slow_trials(path, 0, 0)["optimum"]
    by_action, after_bump, slow, fast = np.zeros(3), 0, 0, 0
    for run in an.run_indices(path):
        for trial in range(after, times.shape[1]):
            log = an.action_log(path, run, trial)
            ends = np.flatnonzero(log["cause"] == "timeout")
            for i in ends:
                by_action[log["action_end"][i]] += 1
                after_bump += i > 0 and log["cause"][i - 1] == "bump"
            slow, fast = (slow + len(ends), fast) if times[run, trial] > factor * optimum else (slow, fast + len(ends))
    print(f"{path}: time-outs after trial {after}: {by_action.sum():.0f}, forward/left/right "
          f"{by_action.astype(int).tolist()}, "
          f"after a bump {after_bump / by_action.sum():.1%}; in trials over {factor} x the optimum "
          f"{slow}, in the others {fast}")


def first_last(path: str, after: int) -> None:
    """Per run: the mean time to goal of the first and last 50 and the last 20
    trials (with its bumps), and the share reaching the goal after ``after``."""
    times, reached, bumps = an.trials(path, "time_to_goal"), an.trials(path, "reached"), an.trials(path, "bumps")
    for run in range(times.shape[0]):
        print(f"{path} run {run}: first 50 trials {np.nanmean(times[run, :50]):.1f} s, last 50 "
              f"{np.nanmean(times[run, -50:]):.1f} s, "
              f"last 20 {np.nanmean(times[run, -20:]):.1f} s ({np.nanmean(bumps[run, -20:]):.1f} bumps a trial); "
              f"goal reached after trial {after} in {np.nanmean(reached[run, after:]):.1%}")


def mu_tails(path: str) -> None:
    """Per run and snapshot: mean, median and 99th percentile of mu, and the share of rules above 0.1."""
    for run in an.run_indices(path):
        s = an.snapshots(path, run)
        cells = [f"trial {int(t)}: mean {np.mean(m):.4f} median {np.median(m):.4f} p99 {np.quantile(m, 0.99):.3f} "
                 f">0.1 {np.mean(m > 0.1):.1%}" for t, m in zip(s["trial"], s["mu"], strict=False)]  # fmt: skip
        print(f"{path} run {run} mu:", "; ".join(cells))


def drops(path: str, after: int, sample: float = 0.1) -> None:
    """How actions end after trial ``after``: the share dropped by the continuation
    stage, the share of drops at the first sensor sample (``sample`` seconds in),
    and the median [A] at the decision."""
    n, dropped, first, sizes = 0, 0, 0, []
    for log in logs_after(path, after):
        drop = log["cause"] == "dropped"
        n += len(drop)
        dropped += drop.sum()
        first += (drop & (log["duration"] <= sample + 1e-9)).sum()
        sizes.append(log["action_set_size"])
    print(f"{path}: after trial {after}, {dropped / n:.0%} of {n} actions dropped, "
          f"{first / dropped:.0%} of them at the "
          f"first sample ({sample} s); median |[A]| {np.median(np.concatenate(sizes)):.0f}")


def covers_in_slow(path: str, factor: float, after: int) -> None:
    """Covering, actions and bumps per trial after ``after``: in the trials
    over ``factor`` x the optimum and in the others."""
    t, optimum = an.trials(path, "time_to_goal"), slow_trials(path, 0, 0)["optimum"]
    slow = t[:, after:] > factor * optimum
    cells = []
    for name in ("covers", "actions", "bumps"):
        v = an.trials(path, name)[:, after:]
        cells.append(f"{name} {np.nanmean(v[slow]):.1f} against {np.nanmean(v[~slow]):.1f}")
    print(f"{path}: per trial after trial {after}, in the trials over {factor} x the "
          "optimum against the others: " + ", ".join(cells))


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("box", metavar="BOX.h5")
    ap.add_argument("photo", metavar="PHOTOTAXIS.h5")
    ap.add_argument("more", nargs="*", metavar="MORE_BOX.h5")
    args = ap.parse_args()
    box, photo, more = args.box, args.photo, args.more
    first_last(box, 100)
    slow_share(box, 3.0, 100)
    after_bumps(box, 100)
    drops(box, 100)
    first_last(photo, 150)
    slow_share(photo, 2.0, 150)
    timeouts(photo, 150, 2.0)
    drops(photo, 150)
    mu_tails(photo)
    for path in more:  # more box histories, logged or not: the slow trials' share and bumps
        slow_share(path, 3.0, 100)
        covers_in_slow(path, 3.0, 100)
