"""Self-adaptive constructivism (:mod:`ncs_des.plugins.builtin.constructivism`):
each offspring adapts its event rate ``psi`` and its addition rate
``omega``, then with probability ``psi`` gains (with probability ``omega``)
or loses a hidden node; a gained node's weights are drawn fresh in their
seeding range.  The draws come in numpy's order: psi's normals, omega's,
one uniform per offspring for the event, one for its kind, then the new
nodes' weights offspring by offspring."""

from __future__ import annotations

import numpy as np

from .jit import kernel
from .mutation import self_adapt
from .stream import random


@kernel
def construct(genome, hidden, psi, omega, node, init_low, init_high, hidden_max, rate_max, s):
    """Constructivism on offspring ``genome`` / ``hidden`` in place; ``node[c]``:
    the hidden node genome column ``c`` belongs to (-1: none)."""
    self_adapt(psi, rate_max, s)
    self_adapt(omega, rate_max, s)
    n = len(hidden)
    event = np.empty(n, dtype=np.bool_)
    add = np.empty(n, dtype=np.bool_)
    for i in range(n):
        event[i] = random(s) < psi[i]
    for i in range(n):
        add[i] = random(s) < omega[i]
    if not event.any():
        return
    for i in range(n):
        if event[i] and add[i] and hidden[i] < hidden_max:
            for c in range(len(node)):
                if node[c] == hidden[i]:
                    genome[i, c] = init_low[c] + (init_high[c] - init_low[c]) * random(s)
    for i in range(n):
        if event[i] and add[i] and hidden[i] < hidden_max:
            hidden[i] += 1
        elif event[i] and not add[i] and hidden[i] > 1:
            hidden[i] -= 1
