"""Sums in numpy's order: ``np.sum`` of a float64 vector is a pairwise sum
(blocks of up to 128 summed with eight accumulators), not a left-to-right
loop, and its last bits depend on that order.  :func:`total` repeats it, so
a compiled stage totals fitness exactly as the numpy code did."""

from __future__ import annotations

import numpy as np

from .jit import kernel


@kernel
def _block(a, lo, n):
    """numpy's sum of ``a[lo : lo + n]`` for ``n <= 128``: eight accumulators, then the rest."""
    if n < 8:
        s = -0.0
        for i in range(lo, lo + n):
            s += a[i]
        return s
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    while i < n - n % 8:
        j = lo + i
        r0 += a[j]
        r1 += a[j + 1]
        r2 += a[j + 2]
        r3 += a[j + 3]
        r4 += a[j + 4]
        r5 += a[j + 5]
        r6 += a[j + 6]
        r7 += a[j + 7]
        i += 8
    s = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        s += a[lo + i]
        i += 1
    return s


@kernel
def total(a):
    """``np.sum(a)`` of a 1-D float64 array, bit for bit: blocks of at most
    128, each longer stretch split in two at a multiple of 8 below its middle
    and the halves' sums added.  (An explicit stack, not recursion: numba
    cannot cache a recursive function.)"""
    n = len(a)
    if n <= 128:
        return 0.0 + _block(a, 0, n)
    los = np.empty(64, dtype=np.int64)  # a stretch of 2**63 elements splits fewer than 64 times
    ns = np.empty(64, dtype=np.int64)
    lefts = np.empty(64)
    waiting = np.zeros(64, dtype=np.int64)  # 0: not split yet, 1: left half pending, 2: right half pending
    top, los[0], ns[0], waiting[0] = 0, 0, n, 0
    value, returned = 0.0, False
    while True:
        if returned:  # ``value`` is the sum of a child of the stretch at ``top``
            if top < 0:
                return 0.0 + value
            if waiting[top] == 1:
                lefts[top], waiting[top] = value, 2
                half = ns[top] // 2
                half -= half % 8
                los[top + 1], ns[top + 1], waiting[top + 1] = los[top] + half, ns[top] - half, 0
                top += 1
                returned = False
            else:
                value = lefts[top] + value
                top -= 1
            continue
        if ns[top] <= 128:
            value = _block(a, los[top], ns[top])
            top -= 1
            returned = True
            continue
        half = ns[top] // 2
        half -= half % 8
        waiting[top] = 1
        los[top + 1], ns[top + 1], waiting[top + 1] = los[top], half, 0
        top += 1
