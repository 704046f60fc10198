"""Matching: the advocated actions of the built-in match stages
(:func:`extra_node`, :func:`any_positive`: numpy's ``argmax`` and ``max``,
NaN included), and [M] from a row of the match cache (:func:`match_set`:
the rules that advocate something, action >= 0, and what each advocates,
in row order; numpy's ``(acts >= 0).nonzero()[0]`` and ``acts[rows]`` in one
call)."""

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


@kernel
def first_highest(values):
    """numpy's ``argmax`` and ``max`` of a 1-D array: the first highest entry
    and its value, or the first NaN (which both numpy calls take as the highest)."""
    best, top = 0, values[0]
    if top != top:
        return 0, top
    for o in range(1, len(values)):
        v = values[o]
        if v != v:
            return o, v
        if v > top:
            best, top = o, v
    return best, top


@kernel
def extra_node(outputs, threshold):
    """``extra_node`` matching of ``(U, k, n_actions + 1)`` outputs: the highest
    output's action, -1 where that is the last ("not for me") node or, with a
    ``threshold`` above 0, where the highest is not above it."""
    U, k, width = outputs.shape
    acts = np.empty((U, k), dtype=np.int64)
    for i in range(U):
        for j in range(k):
            best, top = first_highest(outputs[i, j, :width])
            miss = best == width - 1 or (threshold > 0 and top <= threshold)
            acts[i, j] = -1 if miss else best
    return acts


@kernel
def any_positive(outputs, n_actions, threshold):
    """``any_positive`` matching of ``(U, k, n_actions + controls)`` outputs: the
    highest of the first ``n_actions`` outputs' action where it is above
    ``threshold``, else -1."""
    U, k, _ = outputs.shape
    acts = np.empty((U, k), dtype=np.int64)
    for i in range(U):
        for j in range(k):
            best, top = first_highest(outputs[i, j, :n_actions])
            acts[i, j] = best if top > threshold else -1
    return acts
