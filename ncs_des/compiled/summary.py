"""The rule-base's part of a trial record, in one call: the means of the
first traits (numpy's ``sum(axis=1) / n``, pairwise, bit for bit:
:func:`~.sums.total`) and the rules per connected hidden count (numpy's
``bincount``) with their mean."""

from __future__ import annotations

import numpy as np

from .jit import kernel
from .sums import total


@kernel
def rule_summary(traits, n_means, hidden, hidden_max):
    """``(means, counts, mean_hidden)``: each of the first ``n_means`` rows of
    ``traits`` summed and divided by the number of rules; ``counts[h]`` the
    rules with ``h`` hidden nodes (``0 .. hidden_max``); the mean of ``hidden``."""
    n = len(hidden)
    means = np.empty(n_means)
    for k in range(n_means):
        means[k] = total(traits[k]) / n
    counts = np.zeros(hidden_max + 1, dtype=np.int64)
    for h in hidden:
        counts[h] += 1
    levels = 0
    for h in range(hidden_max + 1):
        levels += counts[h] * h
    return means, counts, float(levels) / n
