"""T-NCS (paper section 8): continuation, semi-Markov reinforcement, a GA per trial.

``tncs`` (continuation, section 8.1).  While an action runs its sensors are
sampled, and each sample is passed through the rules of [A] only:

* none of [A] still matches: drop the action ([A] moves to [A]-1 whole);
* some match ([C], the continue set) and some do not ([D], the drop set):
  roulette over [A] by fitness.  A pick in [D] drops the action, and [A]
  becomes [D] alone ("all members of [C] are removed from [A]") before it
  moves to [A]-1; a pick in [C] continues, and [D] leaves [A] taxed by tau;
* all match: continue.
* On continuing, since a rule's highest output can move with a small change of
  input, the action with the largest summed fitness in [C] becomes the running
  one and the members of [C] advocating anything else are treated like [D].

``tncs_semi_markov`` (reinforcement, section 8.2): the ZCS bucket brigade with
time in place of the fixed discount,

    S[A] <-beta- exp(-phi * t_total) * r  +  exp(-eta * t_i) * S[A]'

``t_total`` is the trial's time when the reward arrives and ``t_i`` the
duration of the paid action set's action: [A]-1 is paid from [A]'s bucket
discounted by the time [A]-1's action took (the plugin keeps that duration
beside the [A]-1 it returns).  Tax tau on [M] - [A] as in ZCS (and on [D], by
the continuation stage).  What a bump pays the paper does not say: with
``bump_ends_chain`` an action set whose action a bump ended is not paid by
the next one (one reading of the bump's "signal to the controlling
algorithm"; off by default, see docs/results.md); with ``bump_tax`` it loses
that fraction of its fitness once it has paid its bucket (a cost, that keeps
fitness positive; 0 by default).  Its
parameters are ``[params.tncs_semi_markov]``; times are seconds, from the
world's ``tick_seconds`` (read at run start).

``tncs_trial_end_ga`` (discovery): never during a trial ("found to cause some
disruption"); ``per_trial`` GA invocations (``[params.tncs_trial_end_ga]``;
paper: two, four offspring) when a trial ends.
"""

from __future__ import annotations

import math
from typing import TypeVar

import numpy as np
from pydantic import Field

from ...compiled import continuation
from ...compiled.stream import stream_of
from ...kernel.outcomes import Cause
from ...oldpaths import renamed
from ...strict import Strict
from ..base import Plugin
from ..hookspecs import hookimpl
from .ga import reproduce
from .zcs import pay_and_tax, tax

EMPTY = np.empty(0, dtype=np.int64)


def continue_or_drop(learner, ctx, x) -> bool:
    """The section 8.1 decision on ``ctx`` (modified in place); True: continue.
    The arithmetic is compiled (:func:`ncs_des.compiled.continuation.decide`)."""
    A = ctx.action_set
    if not len(A):
        return False
    acts = learner.advocacy(A, x[None, :])[0]
    return settle(ctx, *continuation.decide(learner.pop.fitness, A, acts, learner.n_actions,
                                            float(learner.params.tau), stream_of(learner.rng)))


def settle(ctx, answer: int, action: int, kept) -> bool:
    """``ctx`` as :func:`ncs_des.compiled.continuation.decide`'s answer leaves it; True: continue."""
    if answer == continuation.DROP:
        return False
    ctx.action_set = kept
    if answer == continuation.DROP_TO_LEFT:
        return False
    ctx.action = int(action)
    return True


class TNCSContinuation(Plugin[None]):
    """Continuation ``tncs``: continue or drop a running action (section 8.1)."""

    name = "tncs"

    @hookimpl
    def ncs_continue(self, learner, ctx, x):
        return continue_or_drop(learner, ctx, x)


class SemiMarkovParams(Strict):
    reward_discount: float = Field(
        0.01, ge=0, description="T-NCS phi: external reward paid as exp(-phi * t_total), per second (Table 1 lost)"
    )
    internal_discount: float = Field(
        0.05, ge=0, description="T-NCS eta: internal payment discounted by exp(-eta * t_i), per second (Table 1 lost)"
    )
    bump_ends_chain: bool = Field(
        False, description="an action ended by a bump is not paid by the next action set (the bump's signal)"
    )
    bump_tax: float = Field(
        0.0, ge=0, le=1, description="fraction of fitness taken from the action set whose action a bump ended (0: none)"
    )


#: the parameters of a semi-Markov reinforcement (subclasses add their own)
SP = TypeVar("SP", bound=SemiMarkovParams)


class TNCSSemiMarkov(Plugin[SP]):
    """Reinforcement ``tncs_semi_markov``: time-discounted bucket brigade (section 8.2).

    Per run it keeps the world's ``tick_seconds`` and ``prev_duration``, the
    seconds the action of the [A]-1 it last returned lasted (read only while
    that [A]-1 is not empty: the learner empties it between trials)."""

    name = "tncs_semi_markov"
    Params = SemiMarkovParams

    def __init__(self, params: SP) -> None:
        super().__init__(params)
        self.tick_seconds = None  # set at run start
        self.prev_duration = 0.0

    @hookimpl
    def ncs_run_start(self, learner, world, run_index):
        self.tick_seconds = world.tick_seconds

    @hookimpl
    def ncs_checkpoint(self, learner):
        return {"prev_duration": self.prev_duration}

    @hookimpl
    def ncs_restore(self, learner, state):
        self.prev_duration = state["prev_duration"]

    def timed(self, ctx) -> tuple[float, float]:
        """``(seconds the action lasted, the reward discounted by the trial's time when it arrives)``."""
        out, seconds = ctx.outcome, self.tick_seconds
        duration = out.duration * seconds
        reward = out.reward
        if reward:
            reward *= math.exp(-self.params.reward_discount * (ctx.trial_time * seconds + duration))
        return duration, reward

    @hookimpl
    def ncs_reinforce(self, learner, ctx):
        p = self.params
        out = ctx.outcome
        duration, reward = self.timed(ctx)
        pay_and_tax(learner, ctx, math.exp(-p.internal_discount * self.prev_duration), reward)
        if p.bump_tax and out.cause is Cause.BUMP:  # after [A] has paid its bucket to [A]-1
            tax(learner.pop.fitness, ctx.action_set, p.bump_tax)
        if out.terminated or (p.bump_ends_chain and out.cause is Cause.BUMP):
            self.prev_duration = 0.0
            return EMPTY
        self.prev_duration = duration
        return ctx.action_set


class TrialEndParams(Strict):
    per_trial: int = Field(2, ge=0, description="GA invocations at the end of each trial (paper: twice)")


class TNCSTrialEndGA(Plugin[TrialEndParams]):
    """Discovery ``tncs_trial_end_ga``: ``per_trial`` GA invocations at trial end only."""

    name = "tncs_trial_end_ga"
    Params = TrialEndParams

    @hookimpl
    def ncs_discover(self, learner, ctx):
        if not ctx.trial_end:
            return 0
        n = self.params.per_trial
        for _ in range(n):
            reproduce(learner, 2)
        return n

#: the classes' old names (each now its plugin's name), still answered with a DeprecationWarning
__getattr__ = renamed(__name__, {"SemiMarkovReinforcement": "TNCSSemiMarkov", "TrialEndGA": "TNCSTrialEndGA"})
