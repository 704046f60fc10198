"""The ZCS implicit bucket brigade (:mod:`ncs_des.plugins.builtin.zcs`):
[A] pays ``beta`` of its fitness into a bucket, [A]-1 shares ``gamma`` of
it, [A] shares a reward, and [M]-[A] pays the tax ``tau``."""

from __future__ import annotations

from .jit import kernel
from .sums import total


@kernel
def pay_and_tax(f, action_set, prev_action_set, match, in_action_set, beta, gamma, reward, tau):
    """Steps 1-4 of the bucket brigade on fitness ``f``, in place; returns the bucket."""
    n = len(action_set)
    fa = f[action_set]
    bucket = beta * total(fa)
    if reward and n:
        share = beta * reward / n
        for i in range(n):
            f[action_set[i]] = fa[i] * (1.0 - beta) + share
    else:
        for i in range(n):
            f[action_set[i]] = fa[i] * (1.0 - beta)
    if len(prev_action_set):
        paid = gamma * bucket / len(prev_action_set)
        for r in prev_action_set:
            f[r] += paid
    if tau:
        kept = 1.0 - tau
        for i in range(len(match)):
            if not in_action_set[i]:
                f[match[i]] *= kept
    return bucket


@kernel
def tax(f, rows, tau):
    """``f -= tau * f`` for ``rows``, in place (``zcs.tax``'s arithmetic)."""
    if tau != 0.0:
        for r in rows:
            f[r] *= 1.0 - tau
