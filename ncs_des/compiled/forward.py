"""The representations' forward passes, in a stated order.

Every weighted sum is a chain of fused multiply-adds over its terms in index
order, from 0, and the bias added last: ``fma(w[n-1], x[n-1], ... fma(w[0],
x[0], 0.0)) + b``.  That is the order of the BLAS matrix product numpy calls
for several inputs at once (gemm, bit for bit on this project's machines),
but not of the one it calls for a single input (gemv, whose order is the
BLAS build's and the CPU's): a compiled pass gives the same bits for one
input as for many, and on any machine.  A distance's squares are summed in
numpy's pairwise order (:func:`.sums.total`), and exponentials are the C
library's ``exp``, as numpy's are on x86-64 machines without AVX-512.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from .jit import kernel
from .sums import total


def _fused_multiply_add(typingctx, a, b, c):
    def codegen(context, builder, signature, args):
        d = ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [d], ir.FunctionType(d, [d, d, d]))
        return builder.call(fn, args)

    return types.float64(types.float64, types.float64, types.float64), codegen


#: ``fma(a, b, c)``: ``a * b + c`` rounded once (LLVM's ``llvm.fma``), in compiled code
fma: Any = intrinsic(_fused_multiply_add)


@kernel
def gather(genome, rows, start, size):
    """The genome columns ``start .. start + size`` of rules ``rows``, as a new
    ``(len(rows), size)`` array (a gene, for a caller to reshape to its shape)."""
    out = np.empty((len(rows), size))
    for j in range(len(rows)):
        out[j] = genome[rows[j], start:start + size]
    return out


@kernel
def _output_layer(w_out, h, hidden, bias, out):
    """``out[r, o, u]`` = the weighted sum of rule r's first ``hidden[r]``
    activations ``h[r, :, u]`` by ``w_out[r, o, :H]``, plus ``w_out[r, o, H]``
    if ``bias``.  (A disconnected node's activation is 0: leaving it out adds
    nothing.)"""
    k, n_out, width = w_out.shape
    H, U = width - 1, h.shape[2]
    for r in range(k):
        n = min(hidden[r], H)
        for o in range(n_out):
            for u in range(U):
                s = 0.0
                for j in range(n):
                    s = fma(w_out[r, o, j], h[r, j, u], s)
                out[r, o, u] = s + w_out[r, o, H] if bias else s


@kernel
def _sigmoid(z):
    """``1 / (exp(-z) + 1)``: numpy's former four steps (negate, exp, add 1, reciprocal), in one."""
    return 1.0 / (math.exp(-z) + 1.0)


@kernel
def mlp(w_hidden, w_out, hidden, inputs, bias):
    """The MLP's outputs ``(k, n_out, U)`` for inputs ``(U, I)``: sigmoid hidden
    nodes (the first ``hidden[r]`` of rule r), sigmoid outputs.  ``w_hidden``
    ``(k, H, I + 1)`` and ``w_out`` ``(k, n_out, H + 1)`` hold their biases last."""
    k, H, width = w_hidden.shape
    U, n_in = inputs.shape
    h = np.zeros((k, H, U))  # disconnected nodes output nothing
    for r in range(k):
        for j in range(min(hidden[r], H)):
            for u in range(U):
                s = 0.0
                for i in range(n_in):
                    s = fma(w_hidden[r, j, i], inputs[u, i], s)
                h[r, j, u] = _sigmoid(s + w_hidden[r, j, width - 1] if bias else s)
    out = np.empty((k, w_out.shape[1], U))
    _output_layer(w_out, h, hidden, bias, out)
    flat = out.reshape(-1)
    for i in range(flat.size):
        flat[i] = _sigmoid(flat[i])
    return out


@kernel
def rbf(centres, spreads, w_out, hidden, inputs, bias):
    """The RBF rules' outputs ``(k, n_out, U)`` for inputs ``(U, I)``: Gaussian
    hidden nodes ``exp(-||x - c||^2 / (2 s^2))`` (the first ``hidden[r]`` of rule
    r), weighted sums out."""
    k, H, n_in = centres.shape
    U = inputs.shape[0]
    h = np.zeros((k, H, U))
    squares = np.empty(n_in)
    for r in range(k):
        for j in range(min(hidden[r], H)):
            width = 2.0 * (spreads[r, j] * spreads[r, j])
            for u in range(U):
                if n_in < 8:  # numpy's pairwise sum of under 8 terms is one left-to-right chain from -0.0
                    s = -0.0
                    for i in range(n_in):
                        d = centres[r, j, i] - inputs[u, i]
                        s += d * d
                    h[r, j, u] = math.exp(-(0.0 + s) / width)  # (total's 0.0 + chain, for its sign of zero)
                else:
                    for i in range(n_in):
                        d = centres[r, j, i] - inputs[u, i]
                        squares[i] = d * d
                    h[r, j, u] = math.exp(-total(squares) / width)
    out = np.empty((k, w_out.shape[1], U))
    _output_layer(w_out, h, hidden, bias, out)
    return out
