"""Self-adaptive mutation (paper section 2, after Evolution Strategies).

Each offspring first adapts its own rate, ``mu' = mu * exp(N(0, 1))`` (kept
within ``[0, rate_max]``, the allowed range the paper seeds from), then every
connected gene mutates with probability ``mu'`` by adding ``N(0, 1)``
(``step`` scales it), and is clipped to the gene's bounds.  ``rate_max`` and
``step`` are ``[params.self_adaptive]``.  The arithmetic is compiled
(:mod:`ncs_des.compiled.mutation`).  Genes of disconnected hidden nodes are left alone: they do not exist
in the rule until constructivism connects the node with fresh weights.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from ...compiled import mutation as kernels
from ...compiled.stream import stream_of
from ...strict import Strict
from ..base import Plugin
from ..hookspecs import hookimpl


class RateCap(Strict):
    rate_max: float = Field(1.0, gt=0, le=1, description="self-adapted rates are capped here (the seeding range's top)")


class MutationParams(RateCap):
    step: float = Field(1.0, gt=0, description="s.d. of the Gaussian step added to a mutated gene")


def self_adapt(rate: np.ndarray, rng, rate_max: float) -> np.ndarray:
    """``rate * exp(N(0,1))`` per rule, capped at ``rate_max`` (a new array)."""
    out = np.array(rate, dtype=np.float64)
    kernels.self_adapt(out, rate_max, stream_of(rng))
    return out


def mutate_genes(batch, rate: np.ndarray, rng, step: float) -> None:
    """Per-gene mutation of ``batch`` at per-rule ``rate``, in place."""
    layout = batch.layout
    kernels.mutate_genes(batch.genome, batch.hidden, np.ascontiguousarray(rate, dtype=np.float64), layout.connected,
                         layout.hidden_max, layout.low, layout.high, float(step), stream_of(rng))


class SelfAdaptiveMutation(Plugin[MutationParams]):
    """Mutation ``self_adaptive``."""

    name = "self_adaptive"
    Params = MutationParams

    @hookimpl
    def ncs_mutate(self, learner, batch):
        p = self.params
        batch.mu[:] = self_adapt(batch.mu, learner.rng, p.rate_max)
        mutate_genes(batch, batch.mu, learner.rng, p.step)
