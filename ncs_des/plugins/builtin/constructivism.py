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

from ...compiled import constructivism as kernels
from ...compiled.stream import stream_of
from ..base import Plugin
from ..hookspecs import hookimpl
from .mutation import RateCap


class NoConstructivism(Plugin[None]):
    """Constructivism ``none``: the hidden layer never changes."""

    name = "none"

    @hookimpl
    def ncs_construct(self, learner, batch):
        return None


def construct(batch, rng, rate_max: float) -> None:
    """Self-adaptive constructivism on ``batch`` in place (compiled:
    :func:`ncs_des.compiled.constructivism.construct`)."""
    layout = batch.layout
    kernels.construct(batch.genome, batch.hidden, batch.psi, batch.omega, layout.node, layout.init_low,
                      layout.init_high, layout.hidden_max, float(rate_max), stream_of(rng))


class SelfAdaptiveConstructivism(Plugin[RateCap]):
    """Constructivism ``self_adaptive_constructivism``: grow or prune hidden nodes at self-adapted rates."""

    name = "self_adaptive_constructivism"
    Params = RateCap

    @hookimpl
    def ncs_construct(self, learner, batch):
        construct(batch, learner.rng, self.params.rate_max)
