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
discounted by the time [A]-1's action took.  Tax tau on [M] - [A] as in ZCS
(and on [D], by the continuation stage).  With ``bump_ends_chain`` an action
set whose action a bump ended is not paid by the next one (one reading of the
bump's "signal to the controlling algorithm"; off by default, see
docs/results.md).

``tncs_trial_end_ga`` (discovery): never during a trial ("found to cause some
disruption"); ``ga_per_trial`` GA invocations (paper: two, four offspring)
when a trial ends.
"""

from __future__ import annotations

import math

import numpy as np

from ..kernel.events import BUMP
from .ga import reproduce
from .hookspecs import hookimpl
from .selection import roulette
from .zcs import pay_and_tax, tax

EMPTY = np.empty(0, dtype=np.int64)


def continue_or_drop(learner, ctx, x) -> bool:
    """The section 8.1 decision on ``ctx`` (modified in place); True: continue."""
    A = ctx.action_set
    if not len(A):
        return False
    acts = learner.advocacy(A, x[None, :])[0]
    still = acts >= 0
    if not still.any():
        return False
    f = learner.pop.fitness
    tau = learner.params.tau
    if not still.all():
        if not still[roulette(f[A], learner.rng)[0]]:
            ctx.action_set = A[~still]
            return False
        tax(f, A[~still], tau)
        A, acts = A[still], acts[still]
    sums = np.bincount(acts, weights=f[A], minlength=learner.n_actions)
    best = int(np.argmax(sums))
    same = acts == best
    if not same.all():
        tax(f, A[~same], tau)
        A = A[same]
    ctx.action = best
    ctx.action_set = A
    return True


class TNCSContinuation:
    """Continuation ``tncs``: continue or drop a running action (section 8.1)."""

    name = "tncs"

    @hookimpl
    def ncs_continue(self, learner, ctx, x):
        return continue_or_drop(learner, ctx, x)


class SemiMarkovReinforcement:
    """Reinforcement ``tncs_semi_markov``: time-discounted bucket brigade (section 8.2)."""

    name = "tncs_semi_markov"

    @hookimpl
    def ncs_reinforce(self, learner, ctx):
        p = learner.params
        out = ctx.outcome
        seconds = learner.tick_seconds
        duration = out.duration * seconds
        reward = out.reward
        if reward:
            reward *= math.exp(-p.reward_discount * (ctx.trial_time * seconds + duration))
        pay_and_tax(learner, ctx, math.exp(-p.internal_discount * learner.prev_duration), reward)
        if out.done or (p.bump_ends_chain and out.cause == BUMP):
            learner.prev_action_set = EMPTY
            learner.prev_duration = 0.0
        else:
            learner.prev_action_set = ctx.action_set
            learner.prev_duration = duration


class TrialEndGA:
    """Discovery ``tncs_trial_end_ga``: ``ga_per_trial`` GA invocations at trial end only."""

    name = "tncs_trial_end_ga"

    @hookimpl
    def ncs_discover(self, learner, ctx):
        if not ctx.trial_end:
            return 0
        n = learner.params.ga_per_trial
        for _ in range(n):
            reproduce(learner, 2)
        return n
