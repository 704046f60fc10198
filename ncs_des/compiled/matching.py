"""[M] from a row of the match cache: the rules that advocate something
(action >= 0) and what each advocates, in row order (numpy's
``(acts >= 0).nonzero()[0]`` and ``acts[rows]``, in one call)."""

from __future__ import annotations

import numpy as np

from .jit import kernel


@kernel
def match_set(acts):
    """``(rows, actions)`` of the entries of ``acts`` that are >= 0."""
    n = 0
    for a in acts:
        n += a >= 0
    rows = np.empty(n, dtype=np.int64)
    actions = np.empty(n, dtype=acts.dtype)
    j = 0
    for i in range(len(acts)):
        if acts[i] >= 0:
            rows[j] = i
            actions[j] = acts[i]
            j += 1
    return rows, actions
