"""Accuracy-based credit on neural rules (:mod:`ncs_des.plugins.builtin.xcs`):
the prediction array, Butz & Wilson's update of one set, the GA's due test
and the deletion votes, with numpy's arithmetic (weighted sums in the order
of [M], pairwise totals and means)."""

from __future__ import annotations

import numpy as np

from .constructivism import construct
from .jit import kernel
from .mutation import mutate_genes, self_adapt
from .offspring import place
from .roulette import TINY, one_after_another, wheel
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


# ------------------------------------------------------------- one step, fused (:mod:`.moves`)
#: the accuracy-based settings, by position in the ``xcs`` array of :func:`reinforce` and :func:`reproduce`
(BETA, GAMMA, EPSILON0, ALPHA, NU, THETA_GA, FITNESS_REDUCTION, ERROR_REDUCTION, THETA_DEL, DELTA, P_EXPLORE,
 RATE_MAX, STEP, CONSTRUCT, CONSTRUCT_RATE_MAX) = range(15)
#: the rows of the accuracy-based traits in ``traits``, by position in the ``rows`` array
PREDICTION, ERROR, ACCURACY, EXPERIENCE, AS_SIZE, TIME_STAMP = range(6)


@kernel
def _update(traits, at, rows, payoff, xcs):
    update_set(traits[at[EXPERIENCE]], traits[at[PREDICTION]], traits[at[ERROR]], traits[at[AS_SIZE]],
               traits[at[ACCURACY]], traits[0], rows, payoff, xcs[BETA], xcs[EPSILON0], xcs[ALPHA], xcs[NU])


@kernel
def reinforce(traits, at, prev_action_set, action_set, match, match_actions, n_actions, reward, terminated,
              last_reward, xcs):
    """``xcs_reinforcement``: ``[A]-1`` updated towards ``last_reward[0] + gamma
    max PA`` (if not empty), and ``[A]`` towards ``reward`` if the trial
    ended; returns ``([A] carried, [A]-1 credited, [A] credited)``;
    ``last_reward[0]`` becomes ``reward`` when the trial goes on."""
    credited_previous = len(prev_action_set) > 0
    if credited_previous:
        best = 0.0
        if len(match):
            best = best_of(prediction_array(traits[at[PREDICTION]], traits[0], match, match_actions, n_actions))[1]
        _update(traits, at, prev_action_set, last_reward[0] + xcs[GAMMA] * best, xcs)
    if terminated:
        _update(traits, at, action_set, reward, xcs)
        return action_set[:0], credited_previous, True
    last_reward[0] = reward
    return action_set, credited_previous, False


@kernel
def reproduce(traits, at, genome, hidden, parents, birth, ids, next_id, step, rows, xcs, connected, hidden_max, low,
              high, node, init_low, init_high, s, born):
    """``xcs_ga`` in set ``rows`` if it is due: the members' time stamps set
    to ``step``; two parents by roulette on fitness in the set, copied with
    fitness and error reduced, experience 0 and the stamp; self-adaptive
    mutation and (``xcs[CONSTRUCT]``) constructivism; ``xcs_deletion``'s
    victims one after the other; the offspring written there with ids
    ``next_id ..``.  Returns the rows written (none: not due); ``born`` as in
    :func:`~.step.learn`."""
    stamp = traits[at[TIME_STAMP]]
    when = float(step)
    if not ga_due(stamp, rows, when, xcs[THETA_GA]):
        return rows[:0]
    for r in rows:
        stamp[r] = when
    f = traits[0]
    chosen = wheel(f[rows], 2, s)
    kid_genome, kid_traits, kid_hidden, kid_parents = born[:4]
    for j in range(2):
        row = rows[chosen[j]]
        kid_genome[j] = genome[row]
        kid_traits[:, j] = traits[:, row]
        kid_hidden[j] = hidden[row]
        kid_parents[j, 0] = ids[row]
        kid_parents[j, 1] = -1
        kid_traits[0, j] *= xcs[FITNESS_REDUCTION]
        kid_traits[at[ERROR], j] *= xcs[ERROR_REDUCTION]
        kid_traits[at[EXPERIENCE], j] = 0.0
        kid_traits[at[TIME_STAMP], j] = when
    self_adapt(kid_traits[1], xcs[RATE_MAX], s)
    mutate_genes(kid_genome, kid_hidden, kid_traits[1], connected, hidden_max, low, high, xcs[STEP], s)
    if xcs[CONSTRUCT]:
        construct(kid_genome, kid_hidden, kid_traits[2], kid_traits[3], node, init_low, init_high, hidden_max,
                  xcs[CONSTRUCT_RATE_MAX], s)
    mean = total(f) / len(f)
    votes = deletion_votes(mean, f, traits[at[AS_SIZE]], traits[at[EXPERIENCE]], xcs[THETA_DEL], xcs[DELTA])
    arriving = deletion_votes(mean, kid_traits[0].copy(), kid_traits[at[AS_SIZE]].copy(),
                              kid_traits[at[EXPERIENCE]].copy(), xcs[THETA_DEL], xcs[DELTA])
    written = one_after_another(votes, arriving, s)
    place(written, genome, traits, hidden, parents, birth, ids, next_id, step, born)
    return written
