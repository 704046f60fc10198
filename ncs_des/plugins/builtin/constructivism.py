"""Constructivism stages (paper section 4).

``none``: rules keep the hidden nodes they were born with (Figs 2, 3 and 6).

``self_adaptive``: each offspring, after mutation, first adapts its own rates
as mutation does its rate, ``psi' = psi * exp(N(0,1))`` and
``omega' = omega * exp(N(0,1))`` (capped at ``rate_max``,
``[params.self_adaptive_constructivism]``); then with
probability ``psi'`` a constructivism event happens, which with probability
``omega'`` connects a new hidden node (the next one, its input and output
weights seeded afresh as at initialisation) and otherwise disconnects the
last connected node.  The count stays within ``[1, hidden_max]``: an event
that would leave that range changes nothing (the rates still adapt).
"""

from __future__ import annotations

import numpy as np

from ..base import Plugin
from ..hookspecs import hookimpl
from .mutation import RateCap, self_adapt


class NoConstructivism(Plugin[None]):
    """Constructivism ``none``: the hidden layer never changes."""

    name = "none"

    @hookimpl
    def ncs_construct(self, learner, batch):
        return None


def construct(batch, rng, rate_max: float) -> None:
    """Self-adaptive constructivism on ``batch`` in place."""
    batch.psi[:] = self_adapt(batch.psi, rng, rate_max)
    batch.omega[:] = self_adapt(batch.omega, rng, rate_max)
    n = len(batch)
    event = rng.random(n) < batch.psi
    add = rng.random(n) < batch.omega
    if not event.any():
        return
    layout = batch.layout
    grow = event & add & (batch.hidden < layout.hidden_max)
    shrink = event & ~add & (batch.hidden > 1)
    for i in np.flatnonzero(grow).tolist():  # at most a few offspring per GA event
        cols = layout.node_columns(int(batch.hidden[i]))
        batch.genome[i, cols] = rng.uniform(layout.init_low[cols], layout.init_high[cols])
    batch.hidden[grow] += 1
    batch.hidden[shrink] -= 1


class SelfAdaptiveConstructivism(Plugin[RateCap]):
    """Constructivism ``self_adaptive_constructivism``: grow or prune hidden nodes at self-adapted rates."""

    name = "self_adaptive_constructivism"
    Params = RateCap

    @hookimpl
    def ncs_construct(self, learner, batch):
        construct(batch, learner.rng, self.params.rate_max)
