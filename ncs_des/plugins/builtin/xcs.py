"""Accuracy-based NCS: XCS-style credit on neural rules (the paper's section 10,
after Bull & O'Hara 2002; the updates are Butz & Wilson's 2001 algorithmic
description of XCS, for micro-classifiers: every rule is one network, so
numerosity is 1 and there is no subsumption).

Each rule keeps a ``prediction`` p, a prediction ``error`` e, an ``accuracy``
k, an ``experience`` count and an action-set-size estimate ``as_size``
(traits declared by ``xcs_reinforcement``), and a GA ``time_stamp``
(declared by ``xcs_ga``); its ``fitness`` F is the XCS fitness, its accuracy
relative to the sets it was in.  Four plugins, one per stage:

``xcs_prediction_array`` (select_action)
    PA(a) = sum p_j F_j / sum F_j over the members of [M] advocating a (the
    plain mean of their p if their F sum to 0).  Learning: with probability
    ``p_explore`` an advocated action drawn uniformly, else the best; the
    exploit phase takes the best (the lowest action on a tie).

``xcs_reinforcement`` (reinforce)
    With [A]-1 not empty: P = r-1 + gamma * max PA(now), and [A]-1 is
    updated with P.  If the trial ended, [A] is updated with P = r now and
    nothing is carried; else [A] is carried and its reward kept for the next
    step.  Updating a set S with P, in this order (B&W): experience += 1;
    p += l (P - p); e += l (|P - p| - e) (the new p); as_size += l (|S| -
    as_size), with l = 1/experience while experience < 1/beta, else beta;
    then k = 1 if e < epsilon0 else alpha (e / epsilon0)^-nu, and
    F += beta (k / sum_S k - F).  The sets updated, in order, are ``ctx.credited``.

``xcs_ga`` (discover)
    In each set just credited ([A]-1; at a trial's end then [A]), when the mean of (step - time_stamp) over it
    exceeds ``theta_ga``: every member's time stamp becomes the step; two
    parents by roulette on F within the set; each offspring copies its
    parent (no crossover: NCS has none) with F x ``fitness_reduction``, e x
    ``error_reduction``, experience 0 and time stamp the step; then the
    mutation and constructivism stages (self-adaptive mu, psi, omega work
    unchanged) and the deletion stage.

``xcs_deletion`` (delete)
    Roulette on the vote as_size, times mean F / F for a rule with
    experience > ``theta_del`` and F < ``delta`` x mean F (mean over the
    rule-base); one victim after the other, each slot then weighing as its
    newcomer does.

Covering is the scenario's covering stage: a new rule starts with the
declared values (p_I, e_I, experience 0, as_size 1, time stamp 0) and the
fitness covering gives it.  Choices the two papers leave open are the
parameters below; docs/parameters.md gives each with its source.  The
arithmetic is compiled (:mod:`ncs_des.compiled.xcs`).
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from ...compiled import sums
from ...compiled import xcs as kernels
from ...compiled.stream import stream_of
from ...oldpaths import renamed
from ...strict import Strict
from ..base import Plugin
from ..hookspecs import hookimpl
from .selection import one_after_another, roulette


def prediction_array(learner, ctx) -> np.ndarray:
    """PA(a) for every action: the fitness-weighted mean prediction of [M]'s
    members advocating a (their plain mean if their fitness sums to 0; NaN
    for an action nobody in [M] advocates)."""
    pop = learner.pop
    return kernels.prediction_array(pop.trait("prediction"), pop.fitness, ctx.match, ctx.match_actions,
                                    learner.n_actions)


class PredictionArrayParams(Strict):
    p_explore: float = Field(0.5, ge=0, le=1,
                             description="learning: chance of an advocated action drawn uniformly instead of the best")


class XCSPredictionArray(Plugin[PredictionArrayParams]):
    """Action selection ``xcs_prediction_array``."""

    name = "xcs_prediction_array"
    Params = PredictionArrayParams

    @hookimpl
    def ncs_select_action(self, learner, ctx):
        pop = learner.pop
        return int(kernels.select_action(pop.trait("prediction"), pop.fitness, ctx.match, ctx.match_actions,
                                         learner.n_actions, bool(ctx.explore), self.params.p_explore,
                                         stream_of(learner.rng)))


class ReinforcementParams(Strict):
    beta: float = Field(0.2, gt=0, le=1,
                        description="learning rate of prediction, error, set size and fitness (B&W 2001)")
    gamma: float = Field(0.71, ge=0, le=1, description="discount of the next step's best prediction (B&W 2001)")
    epsilon0: float = Field(10.0, gt=0, description="error below which a rule is accurate (1% of Woods1's reward 1000)")
    alpha: float = Field(0.1, gt=0, le=1, description="accuracy fall-off above epsilon0")
    nu: float = Field(5.0, gt=0, description="accuracy exponent")
    prediction_init: float = Field(10.0, description="a fresh rule's prediction p_I (B&W 2001)")
    error_init: float = Field(0.0, ge=0, description="a fresh rule's error e_I (B&W 2001)")


def update_set(pop, rows: np.ndarray, payoff: float, p: ReinforcementParams) -> None:
    """Butz & Wilson's update of the rules ``rows`` (one set, no repeats) towards ``payoff``, in place."""
    kernels.update_set(pop.trait("experience"), pop.trait("prediction"), pop.trait("error"), pop.trait("as_size"),
                       pop.trait("accuracy"), pop.fitness, rows, float(payoff), p.beta, p.epsilon0, p.alpha, p.nu)


class XCSReinforcement(Plugin[ReinforcementParams]):
    """Reinforcement ``xcs_reinforcement``: Q-learning-style credit of [A]-1, and of [A] when the trial ends."""

    name = "xcs_reinforcement"
    Params = ReinforcementParams

    def __init__(self, params=None):
        super().__init__(params)
        # the reward [A]-1 was paid, for its update this step: read only while [A]-1 is not empty, so
        # within a trial (checkpoints fall between trials: nothing to save)
        self.last_reward = 0.0

    @hookimpl
    def ncs_rule_traits(self):
        p = self.params
        return {"prediction": p.prediction_init, "error": p.error_init, "accuracy": 0.0, "experience": 0.0,
                "as_size": 1.0}

    @hookimpl
    def ncs_reinforce(self, learner, ctx):
        p, pop = self.params, learner.pop
        previous = learner.prev_action_set
        credited: tuple[np.ndarray, ...] = ()
        if len(previous):
            best = kernels.best_of(prediction_array(learner, ctx))[1] if len(ctx.match) else 0.0
            update_set(pop, previous, self.last_reward + p.gamma * best, p)
            credited = (previous,)
        reward = float(ctx.outcome.reward)
        if ctx.outcome.terminated:
            update_set(pop, ctx.action_set, reward, p)
            ctx.credited = (*credited, ctx.action_set)
            return ctx.action_set[:0]
        ctx.credited = credited
        self.last_reward = reward
        return ctx.action_set


class GAParams(Strict):
    theta_ga: float = Field(25.0, ge=0,
                            description="GA in a set when its mean steps since the last GA exceed this (B&W 2001)")
    fitness_reduction: float = Field(0.1, ge=0, le=1,
                                     description="an offspring's fitness: its parent's times this (Wilson 1995)")
    error_reduction: float = Field(0.25, ge=0, le=1,
                                   description="an offspring's error: its parent's times this (Wilson 1995)")


class XCSGeneticAlgorithm(Plugin[GAParams]):
    """Discovery ``xcs_ga``: the GA in the set the reinforcement stage just credited."""

    name = "xcs_ga"
    Params = GAParams

    @hookimpl
    def ncs_rule_traits(self):
        return {"time_stamp": 0.0}

    @hookimpl
    def ncs_discover(self, learner, ctx):
        if ctx.trial_end or not ctx.credited:
            return 0
        return sum(self.reproduce(learner, rows) for rows in ctx.credited)  # B&W: [A]-1, then [A] at a trial's end

    def reproduce(self, learner, rows: np.ndarray) -> int:
        """The GA in set ``rows`` if it is due there (1), else nothing (0)."""
        pop, step = learner.pop, float(learner.step_count)
        stamp = pop.trait("time_stamp")
        if not kernels.ga_due(stamp, rows, step, self.params.theta_ga):
            return 0
        stamp[rows] = step
        parents = rows[roulette(pop.fitness[rows], learner.rng, 2)]
        batch = pop.take(parents)
        batch.fitness[:] *= self.params.fitness_reduction
        batch.trait("error")[:] *= self.params.error_reduction
        batch.trait("experience")[:] = 0.0
        batch.trait("time_stamp")[:] = step
        learner.stages.mutate(learner=learner, batch=batch)
        learner.stages.construct(learner=learner, batch=batch)
        learner.replace(batch, "xcs_ga")
        return 1


class DeletionParams(Strict):
    theta_del: float = Field(20.0, ge=0,
                             description="experience above which a low-fitness rule's vote grows (B&W 2001)")
    delta: float = Field(0.1, ge=0, le=1, description="fitness, as a share of the mean, below which it grows")


def deletion_votes(pop, fitness, size, experience, p: DeletionParams) -> np.ndarray:
    """Each rule's deletion vote: ``size``, times mean F / F where experienced and unfit."""
    mean = sums.total(pop.fitness) / pop.size
    return kernels.deletion_votes(mean, np.ascontiguousarray(fitness), np.ascontiguousarray(size),
                                  np.ascontiguousarray(experience), p.theta_del, p.delta)


class XCSDeletion(Plugin[DeletionParams]):
    """Deletion ``xcs_deletion``: roulette on the action-set-size estimate, raised for experienced unfit rules."""

    name = "xcs_deletion"
    Params = DeletionParams

    @hookimpl
    def ncs_select_deletion(self, learner, n, incoming):
        pop, p = learner.pop, self.params
        w = deletion_votes(pop, pop.fitness, pop.trait("as_size"), pop.trait("experience"), p)
        if incoming is None:
            return roulette(w, learner.rng, n)
        arriving = deletion_votes(pop, incoming.fitness, incoming.trait("as_size"), incoming.trait("experience"), p)
        return one_after_another(w, arriving, learner.rng)

#: the classes' old names (each now its plugin's name), still answered with a DeprecationWarning
__getattr__ = renamed(__name__, {"PredictionArraySelection": "XCSPredictionArray"})
