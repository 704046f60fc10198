"""ZCS implicit bucket brigade (Wilson 1994; paper section 2).

    S[A] <-beta- r_imm + gamma * S[A]'

Per step, in this order:
1. each member of [A] pays ``beta * f`` into a bucket;
2. if the previous action set [A]-1 is not empty, its members share
   ``gamma * bucket`` equally;
3. members of [M] not in [A] are taxed: ``f -= tau * f``;
4. a reward ``r`` gives each member of [A] ``beta * r / |[A]|``;
5. [A] becomes [A]-1 (the stage returns it; the learner keeps it), unless
   the trial ended (then [A]-1 is cleared).

A rule can be in both [A] and [A]-1 (it matched two successive states and
advocated both actions); the order above then applies to it in turn.  The
arithmetic is compiled: :func:`ncs_des.compiled.bucket.pay_and_tax`.
"""

from __future__ import annotations

import numpy as np

from ...compiled import bucket
from ...oldpaths import renamed
from ..base import P, Plugin
from ..hookspecs import hookimpl


def tax(f, rows, tau):
    """``f -= tau * f`` for ``rows``, in place."""
    if tau and len(rows):
        f[rows] *= 1.0 - tau


def pay_and_tax(learner, ctx, gamma: float, reward: float) -> None:
    """Steps 1-4 with discount ``gamma`` and ``reward`` (ZCS and T-NCS differ
    only in these two).  The tax touches [M]-[A] only, disjoint from the
    reward's [A]: paying it after step 4 equals paying it between 2 and 4."""
    p = learner.params
    bucket.pay_and_tax(learner.pop.fitness, ctx.action_set, learner.prev_action_set, ctx.match, ctx.in_action_set,
                       p.beta, gamma, float(reward), p.tau)


class ZCSBucketBrigade(Plugin[P]):
    """Reinforcement ``zcs_bucket_brigade``."""

    name = "zcs_bucket_brigade"

    @hookimpl
    def ncs_reinforce(self, learner, ctx) -> np.ndarray:
        pay_and_tax(learner, ctx, learner.params.gamma, ctx.outcome.reward)
        A = ctx.action_set
        return A[:0] if ctx.outcome.terminated else A

#: the classes' old names (each now its plugin's name), still answered with a DeprecationWarning
__getattr__ = renamed(__name__, {"ZCSReinforcement": "ZCSBucketBrigade"})
