"""Self-adaptive mutation (:mod:`ncs_des.plugins.builtin.mutation`): each
offspring's rate ``mu * exp(N(0, 1))`` (capped), then each connected gene
hit with that probability gets ``step * N(0, 1)`` and is clipped to its
bounds.  The draws come in numpy's order: the rates' normals, then one
uniform per gene of every offspring (row by row), then one normal per hit."""

from __future__ import annotations

import numpy as np

from .jit import kernel
from .stream import random, standard_normal


@kernel
def self_adapt(rate, rate_max, s):
    """``rate`` times ``exp(N(0, 1))`` per rule, capped at ``rate_max``, in place."""
    z = np.empty(len(rate))
    for i in range(len(rate)):
        z[i] = standard_normal(s)
    for i in range(len(rate)):
        rate[i] = min(rate[i] * np.exp(z[i]), rate_max)


@kernel
def mutate_genes(genome, hidden, rate, connected, hidden_max, low, high, step, s):
    """Per-gene mutation of ``genome`` (offspring by genes) at per-rule
    ``rate``, in place: genes of nodes beyond ``hidden`` (``connected[h]``,
    the live columns of a rule with ``h`` nodes) are left alone."""
    k, size = genome.shape
    u = np.empty((k, size))
    for i in range(k):
        for c in range(size):
            u[i, c] = random(s)
    some_off = False
    for i in range(k):
        some_off |= hidden[i] < hidden_max
    for i in range(k):
        live = connected[hidden[i]]
        for c in range(size):
            if u[i, c] < rate[i] and (not some_off or live[c]):
                value = genome[i, c] + (standard_normal(s) if step == 1.0 else step * standard_normal(s))
                genome[i, c] = min(max(value, low[c]), high[c])
