"""Comparing settings by their runs (``ncs-des compare``): pure functions on arrays of per-run values.

For each group (a history's runs, or a study point's replicates):

- the median with a percentile bootstrap 95% interval (:func:`median_interval`:
  seeded, 10,000 resamples of the runs with replacement, vectorised);
- against the first group, the two-sided Mann-Whitney U test
  (:func:`scipy.stats.mannwhitneyu`, its exact distribution for small samples
  without ties, else the normal approximation with tie and continuity
  corrections) and the Vargha-Delaney effect size
  A = P(X > Y) + P(X = Y) / 2 = U / (m n), X a run of the group and Y one of
  the first (:func:`vargha_delaney`): 0.5 no difference, 1 every run of the
  group above every run of the first, 0 every one below.

Values that are not finite (a run without the metric) are left out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

RESAMPLES = 10_000  # bootstrap resamples behind each median's interval
LEVEL = 0.95  # the interval's coverage
SEED = 0  # the bootstrap's seed: the same runs give the same interval


def finite(values) -> np.ndarray:
    """The finite values as a float64 array."""
    v = np.asarray(values, dtype=np.float64).ravel()
    return v[np.isfinite(v)]


def median_interval(values, resamples: int = RESAMPLES, seed: int = SEED, level: float = LEVEL):
    """``(median, low, high)`` of the finite ``values``: the sample median and the
    percentile bootstrap interval at ``level`` (the ``(1 - level) / 2`` and
    ``(1 + level) / 2`` quantiles of the medians of ``resamples`` resamples drawn
    with ``numpy.random.default_rng(seed)``).  NaN for no values; for one value
    the interval is that value."""
    v = finite(values)
    if not v.size:
        return math.nan, math.nan, math.nan
    rng = np.random.default_rng(seed)
    medians = np.median(v[rng.integers(0, v.size, size=(resamples, v.size))], axis=1)
    low, high = np.quantile(medians, [(1 - level) / 2, (1 + level) / 2])
    return float(np.median(v)), float(low), float(high)


def mann_whitney(x, y, alternative: str = "two-sided") -> tuple[float, float]:
    """``(U, p)``: the Mann-Whitney U statistic of ``x`` (the number of pairs with
    the x value above the y value, ties counting a half) and the p-value, two-sided
    or (``alternative`` "less" or "greater": that ``x`` tends to be smaller or larger)
    one-sided, by :func:`scipy.stats.mannwhitneyu` (``method="auto"``).  NaN, NaN
    if either sample is empty."""
    a, b = finite(x), finite(y)
    if not a.size or not b.size:
        return math.nan, math.nan
    result = stats.mannwhitneyu(a, b, alternative=alternative)
    return float(result.statistic), float(result.pvalue)


def vargha_delaney(x, y) -> float:
    """Vargha-Delaney A of ``x`` over ``y``: P(X > Y) + P(X = Y) / 2 over all pairs
    (equal to U / (m n)); NaN if either sample is empty."""
    a, b = finite(x), finite(y)
    if not a.size or not b.size:
        return math.nan
    diff = a[:, None] - b[None, :]
    return float(((diff > 0).sum() + 0.5 * (diff == 0).sum()) / diff.size)


@dataclass(frozen=True)
class Row:
    """One group's line of a comparison: its runs' values, median and interval, and
    against the first group U, p and A (NaN for the first group itself)."""

    group: str
    values: tuple[float, ...]
    median: float
    low: float
    high: float
    u: float
    p: float
    a: float


def compare(groups: list[tuple[str, list[float]]], resamples: int = RESAMPLES, seed: int = SEED) -> list[Row]:
    """A :class:`Row` per ``(name, values)`` group, each tested against the first."""
    rows = []
    first = finite(groups[0][1]) if groups else np.empty(0)
    for i, (name, values) in enumerate(groups):
        v = finite(values)
        median, low, high = median_interval(v, resamples, seed)
        u, p = (math.nan, math.nan) if i == 0 else mann_whitney(v, first)
        a = math.nan if i == 0 else vargha_delaney(v, first)
        rows.append(Row(name, tuple(float(x) for x in v), median, low, high, u, p, a))
    return rows
