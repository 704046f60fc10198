"""Accuracy-based credit on neural rules (:mod:`ncs_des.plugins.builtin.xcs`):
the prediction array, Butz & Wilson's update of one set, the GA's due test
and the deletion votes, with numpy's arithmetic (weighted sums in the order
of [M], pairwise totals and means)."""

from __future__ import annotations

import numpy as np

from .jit import kernel
from .roulette import TINY
from .stream import integers, random
from .sums import total


@kernel
def prediction_array(prediction, fitness, match, match_actions, n_actions):
    """PA(a): the fitness-weighted mean prediction of [M]'s members advocating
    ``a`` (their plain mean if their fitness sums to 0; NaN if none does)."""
    weight = np.zeros(n_actions)
    count = np.zeros(n_actions)
    weighted = np.zeros(n_actions)
    plain = np.zeros(n_actions)
    for i in range(len(match)):
        a, r = match_actions[i], match[i]
        p, f = prediction[r], fitness[r]
        weight[a] += f
        count[a] += 1.0
        weighted[a] += p * f
        plain[a] += p
    out = np.empty(n_actions)
    for a in range(n_actions):
        out[a] = weighted[a] / weight[a] if weight[a] > 0 else plain[a] / count[a]
    return out


@kernel
def best_of(pa):
    """``(np.nanargmax(pa), np.nanmax(pa))``: the first largest entry that is not NaN."""
    best = -1
    for a in range(len(pa)):
        if not np.isnan(pa[a]) and (best < 0 or pa[a] > pa[best]):
            best = a
    return best, pa[best]


@kernel
def select_action(prediction, fitness, match, match_actions, n_actions, explore, p_explore, s):
    """``xcs_prediction_array``: an advocated action drawn uniformly with
    probability ``p_explore`` when exploring, else the best of the prediction array."""
    if len(match) == 0:
        return integers(s, n_actions)
    if explore and random(s) < p_explore:  # np.unique(match_actions)[integers(...)]: the advocated in order
        seen = np.zeros(n_actions, dtype=np.bool_)
        for a in match_actions:
            seen[a] = True
        return np.flatnonzero(seen)[integers(s, seen.sum())]
    return best_of(prediction_array(prediction, fitness, match, match_actions, n_actions))[0]


@kernel
def update_set(experience, prediction, error, as_size, accuracy, fitness, rows, payoff, beta, epsilon0, alpha, nu):
    """Butz & Wilson's update of the rules ``rows`` (one set, no repeats) towards ``payoff``, in place."""
    n = len(rows)
    if n == 0:
        return
    kappa = np.empty(n)
    for i in range(n):
        r = rows[i]
        experience[r] += 1.0
        rate = 1.0 / experience[r] if experience[r] < 1.0 / beta else beta
        prediction[r] += rate * (payoff - prediction[r])
        error[r] += rate * (np.abs(payoff - prediction[r]) - error[r])
        as_size[r] += rate * (n - as_size[r])
        e = error[r]
        kappa[i] = 1.0 if e < epsilon0 else alpha * (e / epsilon0) ** -nu
        accuracy[r] = kappa[i]
    share = total(kappa)
    for i in range(n):
        r = rows[i]
        fitness[r] += beta * (kappa[i] / share - fitness[r])


@kernel
def ga_due(time_stamp, rows, step, theta_ga):
    """Whether the GA is due in set ``rows``: the mean steps since its members' last GA exceed ``theta_ga``."""
    return len(rows) > 0 and not step - total(time_stamp[rows]) / len(rows) <= theta_ga


@kernel
def deletion_votes(mean, fitness, size, experience, theta_del, delta):
    """Each rule's deletion vote: ``size``, times ``mean / F`` where experienced and unfit."""
    out = np.empty(len(fitness))
    for i in range(len(fitness)):
        weak = experience[i] > theta_del and fitness[i] < delta * mean
        out[i] = size[i] * mean / max(fitness[i], TINY) if weak else size[i]
    return out
