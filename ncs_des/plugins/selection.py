"""Roulette-wheel selections: of an action, of GA parents, of rules to delete.

All three are the same wheel (:func:`roulette`) over different weights:
the summed fitness each action has in [M] (ZCS action selection), rule fitness
(parents) and reciprocal fitness (deletion).
"""

from __future__ import annotations

import numpy as np

from .hookspecs import hookimpl

#: fitness floor for the reciprocal in deletion (a zero-fitness rule is then
#: the likeliest victim, not a division error).
TINY = 1e-300


def roulette(weights: np.ndarray, rng, n: int = 1) -> np.ndarray:
    """``n`` indices drawn with replacement, each with probability
    ``weights[i] / sum(weights)``.  Zero-weight entries are never drawn; all
    weights zero draws uniformly."""
    cum = np.cumsum(weights)
    total = cum[-1]
    if not total > 0:
        return rng.integers(0, len(weights), n)
    idx = cum.searchsorted(rng.random(n) * total, side="right")
    idx[idx >= len(cum)] = len(cum) - 1  # u * total rounding up to total
    return idx


def action_fitness(learner, ctx) -> np.ndarray:
    """Summed fitness of the members of [M] advocating each action."""
    return np.bincount(
        ctx.match_actions, weights=learner.pop.fitness[ctx.match], minlength=learner.n_actions
    )


class RouletteActionSelection:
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
        total = cum[-1]
        if not total > 0:  # all advocates have zero fitness
            return int(ctx.match_actions[learner.rng.integers(0, len(ctx.match_actions))])
        return min(int(cum.searchsorted(learner.rng.random() * total, side="right")), len(cum) - 1)


class FitnessRouletteParents:
    """Parent selection ``fitness_roulette``: roulette on fitness over the
    whole rule-base (panmictic, with replacement)."""

    name = "fitness_roulette"

    @hookimpl
    def ncs_select_parents(self, learner, n):
        return roulette(learner.pop.fitness, learner.rng, n)


class InverseFitnessDeletion:
    """Deletion ``inverse_fitness_roulette``: roulette on 1/f over the whole
    rule-base."""

    name = "inverse_fitness_roulette"

    @hookimpl
    def ncs_select_deletion(self, learner, n):
        return roulette(np.reciprocal(np.maximum(learner.pop.fitness, TINY)), learner.rng, n)
