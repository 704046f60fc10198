"""Roulette-wheel selections: of an action, of GA parents, of rules to delete.

All three are the same wheel (:func:`roulette`) over different weights:
the summed fitness each action has in [M] (ZCS action selection), rule fitness
(parents) and reciprocal fitness (deletion).
"""

from __future__ import annotations

import numpy as np

from ...oldpaths import renamed
from ..base import P, Plugin
from ..hookspecs import hookimpl

#: fitness floor for the reciprocal in deletion (a zero-fitness rule is then
#: the likeliest victim, not a division error).
TINY = 1e-300


def spin(cum: np.ndarray, rng) -> int:
    """One draw from cumulative weights ``cum`` (whose total is positive)."""
    i = int(cum.searchsorted(rng.random() * cum[-1], side="right"))
    return i if i < len(cum) else len(cum) - 1  # u * total rounding up to total


def roulette(weights: np.ndarray, rng, n: int = 1) -> np.ndarray:
    """``n`` indices drawn with replacement, each with probability
    ``weights[i] / sum(weights)``.  Zero-weight entries are never drawn; all
    weights zero draws uniformly."""
    cum = np.add.accumulate(weights)
    if not cum[-1] > 0:
        return rng.integers(0, len(weights), n)
    if n == 1:
        return np.array([spin(cum, rng)])
    idx = cum.searchsorted(rng.random(n) * cum[-1], side="right")
    return np.minimum(idx, len(cum) - 1, out=idx)


def one_after_another(weights: np.ndarray, arriving: np.ndarray, rng) -> np.ndarray:
    """Deletion of ``len(arriving)`` rows, one after the other, each drawn by
    roulette on ``weights`` (modified in place) and its slot then weighing
    ``arriving[j]``, as its newcomer will (the ``incoming`` contract of
    ``ncs_select_deletion``)."""
    rows = np.empty(len(arriving), dtype=np.int64)
    for j in range(len(arriving)):
        rows[j] = r = spin(np.add.accumulate(weights), rng)
        weights[r] = arriving[j]
    return rows


def inverse(f: np.ndarray) -> np.ndarray:
    """``1 / f`` (a new array), with zero fitness floored at :data:`TINY`."""
    with np.errstate(divide="ignore"):
        w = 1.0 / f
    return w if np.isfinite(w.sum()) else 1.0 / np.maximum(f, TINY)


def match_fitness(learner, ctx) -> np.ndarray:
    """Fitness of [M]'s members: as gathered by the learner, or read now."""
    fm = ctx.match_fitness
    return learner.pop.fitness[ctx.match] if fm is None else fm


def action_fitness(learner, ctx) -> np.ndarray:
    """Summed fitness of the members of [M] advocating each action."""
    return np.bincount(ctx.match_actions, weights=match_fitness(learner, ctx), minlength=learner.n_actions)


class RouletteActionSelection(Plugin[P]):
    """Action selection ``roulette`` (paper section 2): explore by roulette over
    actions weighted by their summed fitness in [M]; exploit (``ctx.explore``
    False) takes the largest sum.  Only actions advocated in [M] are eligible."""

    name = "roulette"

    @hookimpl
    def ncs_select_action(self, learner, ctx):
        if len(ctx.match) == 0:
            return int(learner.rng.integers(0, learner.n_actions))
        w = action_fitness(learner, ctx)
        if not ctx.explore:
            return int(w.argmax()) if w.any() else int(ctx.match_actions[0])
        cum = w.cumsum()
        if not cum[-1] > 0:  # all advocates have zero fitness
            return int(ctx.match_actions[learner.rng.integers(0, len(ctx.match_actions))])
        return spin(cum, learner.rng)


class FitnessRouletteParents(Plugin[None]):
    """Parent selection ``fitness_roulette``: roulette on fitness over the
    whole rule-base (panmictic, with replacement)."""

    name = "fitness_roulette"

    @hookimpl
    def ncs_select_parents(self, learner, n):
        return roulette(learner.pop.fitness, learner.rng, n)


class InverseFitnessRouletteDeletion(Plugin[None]):
    """Deletion ``inverse_fitness_roulette``: roulette on 1/f over the whole
    rule-base."""

    name = "inverse_fitness_roulette"

    @hookimpl
    def ncs_select_deletion(self, learner, n, incoming):
        w = inverse(learner.pop.fitness)
        if incoming is None:
            return roulette(w, learner.rng, n)
        return one_after_another(w, 1.0 / np.maximum(incoming.fitness, TINY), learner.rng)

#: the classes' old names (each now its plugin's name), still answered with a DeprecationWarning
__getattr__ = renamed(__name__, {"InverseFitnessDeletion": "InverseFitnessRouletteDeletion"})
