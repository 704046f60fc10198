"""Gradient-descent RBF rules (the paper's section 10, "gradient descent methods
for determining the parameters of the RBF rules to increase the rate of
learning", after O'Hara & Bull 2003): reinforcement ``zcs_rbf_gradient``
(Woods1) and ``tncs_rbf_gradient`` (T-NCS).

Each is its bucket brigade (``zcs_bucket_brigade``, ``tncs_semi_markov``)
unchanged, plus one gradient step on the rules of every action set the
bucket brigade has just settled.  A set X, taken on input x with action a,
is settled when the payoff it receives is known:

    P = r + g * S(X')      (r its reward, X' the next action set, g the
                            discount: gamma, or exp(-eta t) in T-NCS)
    P = r                  (X was the trial's last set, or its chain was cut)

with S the summed fitness of a set at its own decision, before it paid its
bucket.  That is the target the bucket brigade moves S(X) towards
(S(X) += beta (P - S(X)), the tax aside).  Its relative error

    delta = (P - S(X)) / max(P, S(X))        (in [-1, 1]; 0 when both are 0)

is the target of every rule j of X, as a change of the output it advocated:
y_j = o_a(x; theta_j) + delta.  One step of gradient descent on the squared
error (y_j - o_a)^2 / 2, with y_j held fixed, is

    theta_j += learning_rate * delta * d o_a(x; theta_j) / d theta_j

each change clipped to ``[-max_step, max_step]`` and the genes then to their
bounds (``weight_bounds``; spreads >= ``spread_min``).  With
o_a = sum_h w_ah phi_h(x), phi_h = exp(-||x - c_h||^2 / (2 s_h^2)), over the
connected hidden nodes:

    d o_a / d w_ah = phi_h
    d o_a / d c_hi = w_ah phi_h (x_i - c_hi) / s_h^2     (centres_and_spreads)
    d o_a / d s_h  = w_ah phi_h ||x - c_h||^2 / s_h^3     (centres_and_spreads)

Only action a's weights move (the others' outputs are their own targets);
an output bias, where ``bias`` is on, is left to the GA.  A set that did
better than its fitness predicted advocates its action on x more strongly
(its Gaussians move towards x); one that did worse, less: its rules may stop
matching x, or come to advocate another action.  The rules keep their ids
(a step is not a birth) and their cached match answers are recomputed.

docs/beyond.md says how this relates to O'Hara & Bull's backpropagation.
"""

from __future__ import annotations

import math
from typing import TypeVar

import numpy as np
from pydantic import Field

from ...errors import NcsError
from ...oldpaths import renamed
from ...strict import Strict
from ..base import Plugin
from ..hookspecs import hookimpl
from .mlp import hidden_mask
from .tncs import SemiMarkovParams, TNCSSemiMarkov
from .zcs import ZCSBucketBrigade

#: the genes of an RBF rule (``ncs_des.plugins.builtin.rbf``) a step reads
RBF_GENES = ("centres", "spreads", "w_out")


class GradientParams(Strict):
    learning_rate: float = Field(0.1, ge=0,
                                 description="step size of the gradient step on each settled action set (0: "
                                             "the bucket brigade alone)")
    centres_and_spreads: bool = Field(False,
                                      description="also move the Gaussians' centres and spreads "
                                                  "(else the output weights only)")
    max_step: float = Field(0.1, gt=0,
                            description="no gene moves by more than this in one step (a near-zero "
                                        "spread has a huge gradient)")


class SemiMarkovGradientParams(SemiMarkovParams, GradientParams):
    pass


#: the parameters of a reinforcement taking the gradient step
GP = TypeVar("GP", bound=GradientParams)


def relative_error(payoff: float, strength: float) -> float:
    """``(payoff - strength) / max(payoff, strength)``, 0 when both are 0."""
    top = max(payoff, strength)
    return (payoff - strength) / top if top > 0 else 0.0


def advocated_gradient(genes: dict, hidden, x, action: int, centres_and_spreads: bool) -> dict:
    """d o_action(x) / d theta of RBF rules ``genes`` (rule axis first) with
    ``hidden`` connected nodes: arrays shaped as the genes, by gene name."""
    c, s, w = genes["centres"], genes["spreads"], genes["w_out"]
    H = c.shape[1]
    d = np.asarray(x, dtype=np.float64)[None, None, :] - c  # (k, H, I)
    d2 = (d * d).sum(axis=-1)  # (k, H)
    phi = np.exp(-d2 / (2.0 * s * s)) * hidden_mask(hidden, H)[:, :, 0]
    g_w = np.zeros_like(w)
    g_w[:, action, :H] = phi
    out = {"w_out": g_w}
    if centres_and_spreads:
        live = phi > 0  # a silent node (or a disconnected one) has no gradient, whatever its spread
        g = np.divide(w[:, action, :H] * phi, s * s, out=np.zeros_like(phi), where=live)
        out["centres"] = g[:, :, None] * d
        out["spreads"] = np.divide(g * d2, s, out=np.zeros_like(phi), where=live)
    return out


class GradientStep(Plugin[GP]):
    """The step of this module, for a reinforcement plugin: call :meth:`settle`
    around the bucket brigade.  Keeps the set carried as [A]-1 (its input,
    action, summed fitness and reward) until the next step settles it; a
    checkpoint falls between trials, when there is none."""

    def __init__(self, params: GP) -> None:
        super().__init__(params)
        # (x, action, summed fitness, reward) of the set carried as [A]-1
        self.pending: tuple[np.ndarray, int, float, float] | None = None

    def problem(self, genes) -> str | None:
        """Why rules of genome ``genes`` cannot take the gradient step (or None)."""
        missing = [g for g in RBF_GENES if g not in genes]
        if missing:
            return (f"learner.plugins.reinforce = {self.name!r}: needs representation = \"rbf\" "
                    f"(genes {', '.join(RBF_GENES)}); the rules have no {', '.join(missing)}")  # fmt: skip
        return None

    @hookimpl
    def ncs_validate(self, genes):
        return self.problem(genes)

    def check_rules(self, learner) -> None:
        """The same check at run start, for callers that build a run without validating it."""
        problem = self.problem(learner.pop.genes)
        if problem is not None:
            raise NcsError(problem)

    def settle(self, learner, ctx, reinforce, discount: float, reward: float):
        """Run ``reinforce()`` (the bucket brigade; returns the set to carry),
        then the gradient step on each set it settled; returns what it returned."""
        f = learner.pop.fitness
        strength = float(f[ctx.action_set].sum())  # S(A) before it pays its bucket
        previous = learner.prev_action_set  # as the bucket brigade pays it (overwritten rules already gone)
        carried = reinforce()
        pending, self.pending = self.pending, None
        if len(previous) and pending is not None:
            x, action, earlier, earlier_reward = pending
            self.step(learner, previous, x, action, relative_error(earlier_reward + discount * strength, earlier))
        if carried is not None and len(carried):
            self.pending = (np.array(ctx.x, dtype=np.float64), ctx.action, strength, reward)
        elif len(ctx.action_set):
            self.step(learner, ctx.action_set, ctx.x, ctx.action, relative_error(reward, strength))
        return carried

    def step(self, learner, rows, x, action: int, delta: float) -> None:
        """``theta += learning_rate * delta * d o_action(x) / d theta`` on ``rows``."""
        p = self.params
        if not delta or not p.learning_rate:
            return
        grads = advocated_gradient(learner.pop.genes_of(rows), learner.pop.hidden[rows], x, action,
                                   p.centres_and_spreads)
        scale = p.learning_rate * delta
        learner.adjust(rows, {name: np.clip(scale * g, -p.max_step, p.max_step) for name, g in grads.items()})


class ZCSRBFGradient(GradientStep[GradientParams], ZCSBucketBrigade[GradientParams]):
    """Reinforcement ``zcs_rbf_gradient``: the ZCS bucket brigade and a gradient step on RBF rules."""

    name = "zcs_rbf_gradient"
    Params = GradientParams

    @hookimpl
    def ncs_run_start(self, learner, world, run_index):
        self.check_rules(learner)

    @hookimpl
    def ncs_reinforce(self, learner, ctx):
        reinforce = super().ncs_reinforce
        return self.settle(learner, ctx, lambda: reinforce(learner, ctx), learner.params.gamma, ctx.outcome.reward)


class TNCSRBFGradient(GradientStep[SemiMarkovGradientParams], TNCSSemiMarkov[SemiMarkovGradientParams]):
    """Reinforcement ``tncs_rbf_gradient``: the semi-Markov bucket brigade and a gradient step on RBF rules."""

    name = "tncs_rbf_gradient"
    Params = SemiMarkovGradientParams

    @hookimpl
    def ncs_run_start(self, learner, world, run_index):
        super().ncs_run_start(learner, world, run_index)
        self.check_rules(learner)

    @hookimpl
    def ncs_reinforce(self, learner, ctx):
        discount = math.exp(-self.params.internal_discount * self.prev_duration)  # before the step replaces it
        reward = self.timed(ctx)[1]
        reinforce = super().ncs_reinforce
        return self.settle(learner, ctx, lambda: reinforce(learner, ctx), discount, reward)

#: the classes' old names (each now its plugin's name), still answered with a DeprecationWarning
__getattr__ = renamed(__name__,
                      {"ZCSGradientReinforcement": "ZCSRBFGradient",
                       "SemiMarkovGradientReinforcement": "TNCSRBFGradient"})
