"""Multi-layered perceptron rules (paper section 2).

A rule is a fully connected MLP: ``n_in`` inputs plus a bias, up to
``hidden_max`` sigmoid hidden nodes (each with a bias), and sigmoid output
nodes (each with a bias; how many is the matching stage's business, e.g. one
per action plus the "not for me" node).  Weights are seeded uniformly in
``params.mlp.weight_init`` (paper: [-1, 1], "the maximum allowed range") and
kept within ``params.mlp.weight_bounds`` after mutation.

Genes (rule axis first):
``w_hidden`` ``(hidden_max, n_in + 1)``: input weights of each hidden node, bias last;
``w_out`` ``(n_out, hidden_max + 1)``: hidden-to-output weights, bias last.
Disconnected hidden nodes (index >= the rule's count) output nothing.  With
``bias = false`` the bias columns stay in the genome (one layout for both
settings) but the forward pass ignores them.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from ...compiled import forward
from ...rulebase import GeneSpec
from ...strict import Bounds, Range, Strict
from ..base import Plugin
from ..hookspecs import hookimpl


class WeightParams(Strict):
    """Parameters of a representation whose outputs are weighted sums."""

    bias: bool = Field(True, description="hidden and output nodes have a bias weight")
    weight_init: Range = Field((-1.0, 1.0), description="uniform seeding range of weights (paper: [-1, 1])")
    weight_bounds: Bounds = Field(
        (-1.0, 1.0),
        description="weights clipped to this after mutation ('maximum allowed range'); [-inf, inf]: unbounded"
    )


def hidden_mask(hidden, hidden_max: int) -> np.ndarray:
    """``(k, hidden_max, 1)`` float: 1 for connected hidden nodes."""
    return (np.arange(hidden_max) < np.asarray(hidden)[:, None]).astype(np.float64)[:, :, None]


class MLP(Plugin[WeightParams]):
    """Representation ``mlp``."""

    name = "mlp"
    Params = WeightParams

    @hookimpl
    def ncs_gene_specs(self, params, n_inputs, n_outputs):
        H = params.hidden_max
        init = tuple(self.params.weight_init)
        bounds = tuple(self.params.weight_bounds)
        return {
            "w_hidden": GeneSpec((H, n_inputs + 1), 0, init, bounds),
            "w_out": GeneSpec((n_outputs, H + 1), 1, init, bounds),
        }

    @hookimpl
    def ncs_forward(self, learner, genes, hidden, inputs):
        # compiled: each weighted sum a chain of fused multiply-adds in index order (ncs_des/compiled/forward.py)
        out = forward.mlp(genes["w_hidden"], genes["w_out"], hidden, as_inputs(inputs), self.params.bias)
        return out.transpose(2, 0, 1)  # (k, n_out, U) as the hook's (U, k, n_out)


def as_inputs(inputs) -> np.ndarray:
    """The hook's ``inputs`` as a C-ordered float64 ``(U, I)`` array."""
    return np.ascontiguousarray(inputs, dtype=np.float64)
