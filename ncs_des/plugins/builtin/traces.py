"""Eligibility traces for T-NCS (the paper's section 10, after Q(lambda), Peng &
Williams 1994): reinforcement ``tncs_traces``.

The semi-Markov bucket brigade (``tncs_semi_markov``) pays each action set
only from the next one, so a reward reaches the sets k actions back after k
more visits.  With traces each payment is split along the trial's chain of
action sets instead, the share of a set k actions back in proportion to
``lambda`` to the power of its age, and discounted by the semi-Markov
discount of the time since its action began.  The split keeps the bucket
brigade's conservation: what is paid out is what T-NCS would pay in all (a
first version that paid every earlier set on top of T-NCS's payment made
fitness out of nothing, and every trial ran to its time limit: reproduce/beyond/NOTES.md).

At step t, with A_t, A_t-1, ..., A_t-K the trial's action sets (K at most
``max_age``, and only those whose weight ``lambda^k`` is at least
``min_weight``) and T_k = d_t-1 + ... + d_t-k the seconds of their actions:

* the bucket B_t = beta f(A_t) goes to A_t-k, k = 1..K, as
  w_k exp(-eta T_k) B_t with w_k = lambda^(k-1) / sum_j lambda^(j-1);
* the external reward R_t (discounted exp(-phi t_total) as in T-NCS) goes
  to A_t-k, k = 0..K, as v_k exp(-eta T_k) beta R_t with
  v_k = lambda^k / sum_j lambda^j (T_0 = 0);

each payment shared equally among its set's members still in the rule-base
(a rule overwritten during the trial, by covering, leaves the sets it was
in).  The tax and the bump options are T-NCS's.  With ``lambda`` 0 only
A_t-1 and A_t are paid: ``tncs_semi_markov``, bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import ConfigDict, Field

from ...kernel.outcomes import Cause
from ...oldpaths import renamed
from ..hookspecs import hookimpl
from .tncs import EMPTY, SemiMarkovParams, TNCSSemiMarkov
from .zcs import pay_and_tax, tax


class TraceParams(SemiMarkovParams):
    model_config = ConfigDict(populate_by_name=True)

    lambda_: float = Field(0.5, ge=0, le=1, alias="lambda",
                           description="trace decay: a set k actions back is paid lambda^k")
    max_age: int = Field(50, ge=1, description="action sets further back than this are not paid")
    min_weight: float = Field(1e-3, ge=0, description="nor are those whose weight lambda^k exp(-eta t) is below this")


def pay_earlier(f, sets, ids_now, amount: float, weights) -> None:
    """Pay ``amount x weight`` to each earlier set, shared equally among its members still in the rule-base."""
    for (rows, ids), w in zip(sets, weights, strict=False):
        alive = rows[ids_now[rows] == ids]
        if len(alive):  # as the learner cleans [A]-1 of overwritten rules before it is paid
            f[alive] += amount * w / len(alive)


class TNCSTraces(TNCSSemiMarkov[TraceParams]):
    """Reinforcement ``tncs_traces``: the semi-Markov bucket brigade with eligibility traces."""

    name = "tncs_traces"
    Params = TraceParams

    def __init__(self, params: TraceParams) -> None:
        super().__init__(params)
        # earlier sets: (rows, their ids, seconds), newest first
        self.history: list[tuple[np.ndarray, np.ndarray, float]] = []

    @hookimpl
    def ncs_reinforce(self, learner, ctx):
        p = self.params
        out = ctx.outcome
        duration, reward = self.timed(ctx)
        f = learner.pop.fitness
        if not len(learner.prev_action_set):
            self.history = []  # a new trial (checkpoints fall between trials: nothing to save), or a cut chain
        chain = self.history
        if not p.lambda_ or not chain or (len(chain) == 1 and not reward):  # only A_t-1 and A_t paid: T-NCS's payments
            pay_and_tax(learner, ctx, math.exp(-p.internal_discount * self.prev_duration), reward)
        else:
            ages = np.arange(len(chain) + 1)  # 0: A_t, k: A_t-k
            trace = p.lambda_**ages
            decay = np.exp(-p.internal_discount * np.concatenate([[0.0], np.cumsum([d for _, _, d in chain])]))
            # the bucket's split over k >= 1, the reward's over k >= 0
            w, v = trace[:-1] / trace[:-1].sum(), trace / trace.sum()
            bucket = learner.params.beta * f[ctx.action_set].sum()  # before [A] pays it (zcs.bucket_brigade's)
            # A_t pays its bucket, takes its share v_0 of the reward and A_t-1 its share w_1 of the bucket
            pay_and_tax(learner, ctx, w[0] * decay[1], v[0] * reward)
            ids = learner.pop.ids
            earlier = [(rows, born) for rows, born, _ in chain]
            pay_earlier(f, earlier[1:], ids, bucket, w[1:] * decay[2:])
            if reward:
                pay_earlier(f, earlier, ids, learner.params.beta * reward, v[1:] * decay[1:])
        if p.bump_tax and out.cause is Cause.BUMP:
            tax(f, ctx.action_set, p.bump_tax)
        if out.terminated or (p.bump_ends_chain and out.cause is Cause.BUMP):
            self.prev_duration = 0.0
            self.history = []
            return EMPTY
        self.prev_duration = duration
        A = ctx.action_set
        self.history.insert(0, (A.copy(), learner.pop.ids[A], duration))
        weight = p.lambda_ ** np.arange(1, len(self.history) + 1)
        keep = min(p.max_age, int(np.sum(weight >= p.min_weight))) if p.lambda_ else 1
        del self.history[max(keep, 1) :]
        return A

#: the classes' old names (each now its plugin's name), still answered with a DeprecationWarning
__getattr__ = renamed(__name__, {"TraceReinforcement": "TNCSTraces"})
