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


def sigmoid_(z):
    """The logistic function, in place (the forward pass owns its temporaries)."""
    np.negative(z, out=z)
    np.exp(z, out=z)
    z += 1.0
    return np.reciprocal(z, out=z)


def output_layer(w_out, h, bias: bool = True) -> np.ndarray:
    """Weighted sums of hidden activations ``h`` ``(k, H, U)`` by ``w_out``
    ``(k, n_out, H + 1)`` (bias last), as ``(k, n_out, U)``: transpose with
    ``.transpose(2, 0, 1)`` for the hook's ``(U, k, n_out)``.  Shared by every
    representation whose outputs are a weighted sum of its hidden nodes."""
    H = h.shape[1]
    out = np.matmul(w_out[:, :, :H], h)
    if bias:
        out += w_out[:, :, H:]
    return out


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
        w_h = genes["w_hidden"]  # (k, H, I+1), bias last
        k, H, width = w_h.shape
        # one 2-D product for all rules' hidden nodes, then the biases
        bias = self.params.bias
        pre = w_h[:, :, :-1].reshape(k * H, width - 1) @ np.asarray(inputs, dtype=np.float64).T
        if bias:
            pre += w_h[:, :, -1].reshape(k * H, 1)
        h = sigmoid_(pre).reshape(k, H, -1)  # (k, H, U)
        if hidden.min() < H:
            h *= hidden_mask(hidden, H)
        return sigmoid_(output_layer(genes["w_out"], h, bias)).transpose(2, 0, 1)
