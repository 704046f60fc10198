"""Radial basis function rules (paper section 6, and T-NCS in section 8).

A rule's hidden nodes are Gaussians, each with a centre per input and a
spread; its outputs are weighted sums of the hidden activations (plus a bias
when ``bias`` is on):

    phi_j(x) = exp(-||x - c_j||^2 / (2 * s_j^2))
    o_k(x)   = sum_j w_kj * phi_j(x) [+ b_k]

Why the RBF scenarios turn the bias off and set the matching ``threshold``:
the paper says RBF rules start *specific* and that the seeding spreads set
how specific a rule is.  That holds only if a rule whose Gaussians are silent
on an input does not match it: with no bias a silent rule's outputs are all
near 0, and a threshold on the advocated output makes "near 0" a miss.  With a
bias, a rule far from its centres answers with its biases alone, and matches
everywhere or nowhere (docs/results.md, Fig. 6, measures both).

Genes (rule axis first): ``centres`` ``(hidden_max, n_in)`` seeded in
``centre_init`` (paper: [0, 1]); ``spreads`` ``(hidden_max,)`` seeded in
``spread_init`` (paper: [0, 1]) and kept at or above ``spread_min`` after
mutation (a spread must stay positive); ``w_out`` ``(n_out, hidden_max + 1)``
as for the MLP (bias last), seeded in ``weight_init`` and clipped to
``weight_bounds`` (all in ``[params.rbf]``).
Disconnected hidden nodes output nothing.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field, field_validator

from ...compiled import forward
from ...rulebase import GeneSpec
from ...strict import Range
from ..base import Plugin
from ..hookspecs import hookimpl
from .mlp import WeightParams, as_inputs


class RBFParams(WeightParams):
    centre_init: Range = Field((0.0, 1.0), description="uniform seeding range of the centres (paper: [0, 1])")
    spread_init: Range = Field((0.0, 1.0), description="uniform seeding range of the spreads (paper: [0, 1])")
    spread_min: float = Field(0.01, gt=0, description="spreads are kept at or above this after mutation")

    @field_validator("spread_init")
    @classmethod
    def _positive(cls, v):
        if v[0] < 0 or v[1] <= 0:
            raise ValueError("a spread is a width: the range needs 0 <= low and 0 < high")
        return v


class RBF(Plugin[RBFParams]):
    """Representation ``rbf``."""

    name = "rbf"
    Params = RBFParams

    @hookimpl
    def ncs_gene_specs(self, params, n_inputs, n_outputs):
        H = params.hidden_max
        p = self.params
        weights = (tuple(p.weight_init), tuple(p.weight_bounds))
        return {
            "centres": GeneSpec((H, n_inputs), 0, tuple(p.centre_init), None),
            "spreads": GeneSpec((H,), 0, tuple(p.spread_init), (p.spread_min, np.inf)),
            "w_out": GeneSpec((n_outputs, H + 1), 1, *weights),
        }

    @hookimpl
    def ncs_forward(self, learner, genes, hidden, inputs):
        # compiled, in a stated order (ncs_des/compiled/forward.py)
        out = forward.rbf(genes["centres"], genes["spreads"], genes["w_out"], hidden, as_inputs(inputs),
                          self.params.bias)
        return out.transpose(2, 0, 1)  # (k, n_out, U) as the hook's (U, k, n_out)
