"""Roulette-wheel selections: of an action, of GA parents, of rules to delete.

All three are the same wheel (:func:`roulette`) over different weights:
the summed fitness each action has in [M] (ZCS action selection), rule fitness
(parents) and reciprocal fitness (deletion).  The arithmetic is compiled
(:mod:`ncs_des.compiled.roulette`); the functions here take a numpy
``Generator`` and draw from its stream.
"""

from __future__ import annotations

import numpy as np

from ...compiled import roulette as wheels
from ...compiled.stream import stream_of
from ...oldpaths import renamed
from ..base import P, Plugin
from ..hookspecs import hookimpl

#: fitness floor for the reciprocal in deletion (a zero-fitness rule is then
#: the likeliest victim, not a division error).
TINY = wheels.TINY


def _floats(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


def roulette(weights: np.ndarray, rng, n: int = 1) -> np.ndarray:
    """``n`` indices drawn with replacement, each with probability
    ``weights[i] / sum(weights)``.  Zero-weight entries are never drawn; all
    weights zero draws uniformly."""
    return wheels.wheel(_floats(weights), n, stream_of(rng))


def one_after_another(weights: np.ndarray, arriving: np.ndarray, rng) -> np.ndarray:
    """Deletion of ``len(arriving)`` rows, one after the other, each drawn by
    roulette on ``weights`` (a float64 array, modified in place) and its slot
    then weighing ``arriving[j]``, as its newcomer will (the ``incoming``
    contract of ``ncs_select_deletion``)."""
    return wheels.one_after_another(weights, _floats(arriving), stream_of(rng))


def inverse(f: np.ndarray) -> np.ndarray:
    """``1 / f`` (a new array), with zero fitness floored at :data:`TINY`."""
    return wheels.reciprocal(_floats(f))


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
        return int(wheels.select_action(ctx.match_actions, _floats(match_fitness(learner, ctx)), learner.n_actions,
                                        bool(ctx.explore), stream_of(learner.rng)))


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
        if incoming is None:
            return roulette(inverse(learner.pop.fitness), learner.rng, n)
        return wheels.victims(learner.pop.fitness, _floats(incoming.fitness), stream_of(learner.rng))

#: the classes' old names (each now its plugin's name), still answered with a DeprecationWarning
__getattr__ = renamed(__name__, {"InverseFitnessDeletion": "InverseFitnessRouletteDeletion"})
