"""Curves from per-trial data: the paper's moving average and means over runs."""

from __future__ import annotations

import numpy as np

from ..history.reader import trials


def moving_average(x, window: int = 50) -> np.ndarray:
    """Trailing moving average along the last axis (the paper's performance measure).

    Entry t is the mean of ``x[..., t-window+1 .. t]``; the first ``window-1``
    entries average over what is available.  Works row-wise on 2-D input.
    Computed from a cumulative sum, so a NaN poisons every later entry of its
    row (fine for the trailing NaN padding of ``trials``).
    """
    if int(window) < 1:
        raise ValueError(f"moving_average: window must be >= 1, got {window}")
    a = np.asarray(x, dtype=np.float64)
    n = a.shape[-1]
    c = np.concatenate([np.zeros(a.shape[:-1] + (1,)), np.cumsum(a, axis=-1)], axis=-1)
    hi = np.arange(1, n + 1)
    lo = np.maximum(0, hi - int(window))
    return (c[..., hi] - c[..., lo]) / (hi - lo)


def mean_over_runs(a: np.ndarray) -> np.ndarray:
    """Column means over runs, ignoring NaN padding (NaN where no run has data, no warning)."""
    a = np.asarray(a, dtype=np.float64)
    ok = np.isfinite(a)
    count = ok.sum(axis=0)
    total = np.where(ok, a, 0.0).sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def run_mean_moving_average(path, name: str, window: int = 50, runs=None) -> tuple[np.ndarray, np.ndarray]:
    """(per-run moving averages, their mean over runs) of a per-trial dataset: what figures plot."""
    per_run = moving_average(trials(path, name, runs), window)
    return per_run, mean_over_runs(per_run)
