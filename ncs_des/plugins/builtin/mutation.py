"""Self-adaptive mutation (paper section 2, after Evolution Strategies).

Each offspring first adapts its own rate, ``mu' = mu * exp(N(0, 1))`` (kept
within ``[0, rate_max]``, the allowed range the paper seeds from), then every
connected gene mutates with probability ``mu'`` by adding ``N(0, 1)``
(``step`` scales it), and is clipped to the gene's bounds.  ``rate_max`` and
``step`` are ``[params.self_adaptive]``.  Genes of disconnected hidden nodes are left alone: they do not exist
in the rule until constructivism connects the node with fresh weights.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from ...strict import Strict
from ..base import Plugin
from ..hookspecs import hookimpl


class RateCap(Strict):
    rate_max: float = Field(1.0, gt=0, le=1, description="self-adapted rates are capped here (the seeding range's top)")


class MutationParams(RateCap):
    step: float = Field(1.0, gt=0, description="s.d. of the Gaussian step added to a mutated gene")


def self_adapt(rate: np.ndarray, rng, rate_max: float) -> np.ndarray:
    """``rate * exp(N(0,1))`` per rule, capped at ``rate_max``."""
    return np.minimum(rate * np.exp(rng.standard_normal(len(rate))), rate_max)


def mutate_genes(batch, rate: np.ndarray, rng, step: float) -> None:
    """Per-gene mutation of ``batch`` at per-rule ``rate``, in place."""
    layout = batch.layout
    g = batch.genome
    hit = rng.random(g.shape) < rate[:, None]
    if batch.hidden.min() < layout.hidden_max:  # some nodes disconnected: leave their genes alone
        hit &= layout.connected[batch.hidden]
    where = hit.nonzero()
    noise = rng.standard_normal(len(where[0]))
    values = g[where] + (noise if step == 1.0 else step * noise)
    if layout.common_bounds is not None:  # only mutated genes can leave their bounds
        values = np.clip(values, *layout.common_bounds)
    elif layout.bounded:
        cols = where[1]
        values = np.minimum(np.maximum(values, layout.low[cols]), layout.high[cols])
    g[where] = values


class SelfAdaptiveMutation(Plugin[MutationParams]):
    """Mutation ``self_adaptive``."""

    name = "self_adaptive"
    Params = MutationParams

    @hookimpl
    def ncs_mutate(self, learner, batch):
        p = self.params
        batch.mu[:] = self_adapt(batch.mu, learner.rng, p.rate_max)
        mutate_genes(batch, batch.mu, learner.rng, p.step)
