"""Print the numbers reproduce/arena/NOTES.md quotes in "The mutation rate's
allowed range" (why the mean mutation rate rises): each T-NCS history's mean and median mu against what the
GA's own operators give when selection ignores mu (neutral drift).

    .venv/bin/python reproduce/woods1/mu_drift.py HISTORY.h5 [MORE.h5 ...]

The neutral model replays a run's births with no selection on mu: each
offspring (two per GA event, ``ga_events`` of the history) copies a rule
picked uniformly, adapts its rate with the product's own ``self_adapt``
(mu' = mu exp(N(0,1)), capped at ``params.self_adaptive.rate_max``) and
overwrites a uniformly picked rule; each covering rule (``covers``) overwrites
one with a fresh rate from ``learner.mu_init``. Without the cap, the mean of
mu then grows by a factor of exp((e^0.5 - 1) k / N) after k births into N
rules, and its median not at all: mu's log only diffuses.
"""

import argparse

import numpy as np

from ncs_des import analysis as an
from ncs_des.plugins.builtin.mutation import self_adapt

REPLICATES = 400  # neutral populations replayed per history


def neutral(n: int, mu_init, cap: float, births: np.ndarray, covers: np.ndarray, seed: int = 0):
    """Mean and median mu after each trial of ``REPLICATES`` neutral populations of ``n`` rules."""
    rng = np.random.default_rng(seed)
    mu = rng.uniform(*mu_init, size=(REPLICATES, n))
    rows = np.arange(REPLICATES)
    means, medians = [], []
    for b, c in zip(births.astype(int), covers.astype(int), strict=False):
        for _ in range(b):
            child = self_adapt(mu[rows, rng.integers(n, size=REPLICATES)], rng, cap)
            mu[rows, rng.integers(n, size=REPLICATES)] = child
        for _ in range(c):
            mu[rows, rng.integers(n, size=REPLICATES)] = rng.uniform(*mu_init, size=REPLICATES)
        means.append(mu.mean())
        medians.append(np.median(mu, axis=1).mean())
    return np.array(means), np.array(medians)


def report(path: str) -> None:
    s = an.resolved_scenario(path)
    n, mu_init = s["learner"]["population"], s["learner"]["mu_init"]
    cap = s.get("params", {}).get("self_adaptive", {}).get("rate_max", 1.0)
    mean_mu = an.trials(path, "mean_mu")
    births = 2 * np.nanmean(an.trials(path, "ga_events"), axis=0)
    covers = np.round(np.nanmean(an.trials(path, "covers"), axis=0))
    pred_mean, pred_median = neutral(n, mu_init, cap, births, covers)
    medians = {}
    for run in an.run_indices(path):
        snap = an.snapshots(path, run)
        for t, m in zip(snap["trial"].tolist(), snap["mu"], strict=False):
            medians.setdefault(t, []).append(np.median(m))
    k = np.cumsum(births)
    print(f"{path}: N = {n}, mu seeded in {mu_init}, cap {cap}; {mean_mu.shape[0]} runs")
    print("  trial  births  measured mean (runs' range)      neutral mean  growth exp(0.649 k/N)  "
          "measured median  neutral median")
    for t in sorted(medians):
        i = min(t, mean_mu.shape[1]) - 1  # snapshot "trial t" is taken after t trials
        col = mean_mu[:, i]
        growth = np.mean(mu_init) * np.exp((np.exp(0.5) - 1) * k[i] / n)
        print(f"  {t:5d}  {k[i]:6.0f}  {np.nanmean(col):.4f} ({np.nanmin(col):.4f}-{np.nanmax(col):.4f})"
              f"        {pred_mean[i]:.4f}        {growth:.4f}               "
              f"{np.mean(medians[t]):.4f}           {pred_median[i]:.4f}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("histories", nargs="*", metavar="HISTORY.h5")
    for history in ap.parse_args().histories:
        report(history)
