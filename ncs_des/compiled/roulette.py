"""Roulette wheels: of an action over [M]'s summed fitness, of GA parents
over fitness, of victims over reciprocal fitness (one after another).

The arithmetic of :mod:`ncs_des.plugins.builtin.selection`'s wheels, draw
for draw: a cumulative sum left to right, one uniform per spin scaled by the
total, the first entry above it (``searchsorted(side="right")``).
"""

from __future__ import annotations

import numpy as np

from .jit import kernel
from .stream import integers, random
from .sums import total

#: fitness floor for the reciprocal in deletion
TINY = 1e-300


@kernel
def pick(cum, u):
    """The first index whose cumulative weight exceeds ``u`` (the last if none does)."""
    lo, hi = 0, len(cum)
    while lo < hi:
        mid = (lo + hi) >> 1
        if cum[mid] <= u:
            lo = mid + 1
        else:
            hi = mid
    return lo if lo < len(cum) else len(cum) - 1


@kernel
def spin(cum, s):
    """One draw from cumulative weights ``cum`` whose total is positive."""
    return pick(cum, random(s) * cum[-1])


@kernel
def wheel(weights, n, s):
    """``n`` indices drawn with replacement, each with probability ``weights[i] / sum``;
    all weights zero: uniformly."""
    cum = np.cumsum(weights)
    out = np.empty(n, dtype=np.int64)
    if not cum[-1] > 0:
        for j in range(n):
            out[j] = integers(s, len(weights))
        return out
    if n == 1:
        out[0] = spin(cum, s)
        return out
    u = np.empty(n)
    for j in range(n):
        u[j] = random(s)
    for j in range(n):
        out[j] = pick(cum, u[j] * cum[-1])
    return out


@kernel
def action_weights(match_actions, match_fitness, n_actions):
    """Summed fitness of the members of [M] advocating each action (``np.bincount`` with weights)."""
    w = np.zeros(n_actions)
    for i in range(len(match_actions)):
        w[match_actions[i]] += match_fitness[i]
    return w


@kernel
def select_action(match_actions, match_fitness, n_actions, explore, s):
    """ZCS action selection: explore by roulette over the actions' summed
    fitness in [M], exploit the largest sum (:class:`RouletteActionSelection`)."""
    if len(match_actions) == 0:
        return integers(s, n_actions)
    w = action_weights(match_actions, match_fitness, n_actions)
    if not explore:
        best, advocated = 0, False
        for a in range(n_actions):
            advocated |= w[a] != 0
            if w[a] > w[best]:
                best = a
        return best if advocated else match_actions[0]
    cum = np.cumsum(w)
    if not cum[-1] > 0:
        return match_actions[integers(s, len(match_actions))]
    return spin(cum, s)


@kernel
def reciprocal(f):
    """``1 / f``, with zero fitness floored at :data:`TINY` when the plain
    reciprocals do not sum to a finite number (as ``selection.inverse``)."""
    w = np.empty(len(f))
    for i in range(len(f)):
        w[i] = 1.0 / f[i]
    if np.isfinite(total(w)):
        return w
    for i in range(len(f)):
        w[i] = 1.0 / max(f[i], TINY)
    return w


@kernel
def one_after_another(weights, arriving, s):
    """Victims for ``len(arriving)`` newcomers, one after the other, each by
    roulette on ``weights`` (changed in place: the victim's slot then weighs
    its newcomer's ``arriving[j]``)."""
    rows = np.empty(len(arriving), dtype=np.int64)
    for j in range(len(arriving)):
        r = spin(np.cumsum(weights), s)
        rows[j] = r
        weights[r] = arriving[j]
    return rows


@kernel
def victims(f, incoming_fitness, s):
    """Deletion ``inverse_fitness_roulette`` of ``len(incoming_fitness)`` rows."""
    arriving = np.empty(len(incoming_fitness))
    for j in range(len(incoming_fitness)):
        arriving[j] = 1.0 / max(incoming_fitness[j], TINY)
    return one_after_another(reciprocal(f), arriving, s)
