"""A numpy ``Generator``'s random stream, drawn from compiled code.

:func:`stream_of` gives a small integer array naming the generator's bit
generator (its state's address and its ``next_uint64``, ``next_uint32`` and
``next_double`` functions, from numpy's documented ``ctypes`` interface).
Compiled kernels draw through it with :func:`random`, :func:`standard_normal`
and :func:`integers`, which are numpy's own algorithms (``random``,
``standard_normal``'s ziggurat with numpy's tables, ``integers``' bounded
Lemire method): drawing in a kernel and drawing in Python advance one state
and give the same numbers, so a compiled stage and its numpy original
consume the run's stream identically.  The array is valid while the
generator lives (its state is changed in place by ``bit_generator.state =
...``, which a checkpoint's restore does, so the addresses stay right).
"""

from __future__ import annotations

import ctypes

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

# numpy's ziggurat tables for the standard normal, as numba ships them (copied from numpy's
# ziggurat_constants.h; tests/test_compiled.py checks the draws against numpy's, bit for bit)
from numba.np.random._constants import fi_double, ki_double, wi_double, ziggurat_nor_inv_r, ziggurat_nor_r

from .jit import kernel

#: positions in a stream array (:func:`stream_of`)
STATE, NEXT_UINT64, NEXT_UINT32, NEXT_DOUBLE = range(4)


#: the streams of the generators asked for most recently: id -> (generator, stream); the generator
#: is kept so that its id cannot be reused while it is here
_recent: dict[int, tuple[np.random.Generator, np.ndarray]] = {}
RECENT = 16


def stream_of(rng: np.random.Generator) -> np.ndarray:
    """The int64 array ``[state, next_uint64, next_uint32, next_double]`` of ``rng``'s bit generator."""
    known = _recent.get(id(rng))
    if known is not None and known[0] is rng:
        return known[1]
    c = rng.bit_generator.ctypes
    address = [ctypes.cast(fn, ctypes.c_void_p).value for fn in (c.next_uint64, c.next_uint32, c.next_double)]
    stream = np.array([c.state_address, *address], dtype=np.int64)
    if len(_recent) >= RECENT:
        del _recent[next(iter(_recent))]
    _recent[id(rng)] = (rng, stream)
    return stream


def _caller(result_ir: ir.Type, result: types.Type):
    """An intrinsic ``call(function_address, state_address) -> result`` of a C ``result f(void *state)``."""

    @intrinsic
    def call(typingctx, function, state):
        def codegen(context, builder, signature, args):
            void_p = ir.IntType(8).as_pointer()
            fn = builder.inttoptr(args[0], ir.FunctionType(result_ir, [void_p]).as_pointer())
            return builder.call(fn, [builder.inttoptr(args[1], void_p)])

        return result(types.int64, types.int64), codegen

    return call


_uint64 = _caller(ir.IntType(64), types.uint64)
_uint32 = _caller(ir.IntType(32), types.uint32)
_double = _caller(ir.DoubleType(), types.float64)


@kernel
def random(s):
    """``rng.random()``: one double in [0, 1)."""
    return _double(s[NEXT_DOUBLE], s[STATE])


@kernel
def standard_normal(s):
    """``rng.standard_normal()``: numpy's ziggurat, draw for draw."""
    while True:
        r = _uint64(s[NEXT_UINT64], s[STATE])
        idx = r & 0xFF
        r >>= 8
        sign = r & 0x1
        rabs = (r >> 1) & 0x000FFFFFFFFFFFFF
        x = rabs * wi_double[idx]
        if sign & 0x1:
            x = -x
        if rabs < ki_double[idx]:
            return x
        if idx == 0:
            while True:
                xx = -ziggurat_nor_inv_r * np.log1p(-_double(s[NEXT_DOUBLE], s[STATE]))
                yy = -np.log1p(-_double(s[NEXT_DOUBLE], s[STATE]))
                if yy + yy > xx * xx:
                    if (rabs >> 8) & 0x1:
                        return -(ziggurat_nor_r + xx)
                    return ziggurat_nor_r + xx
        else:
            u = _double(s[NEXT_DOUBLE], s[STATE])
            if (fi_double[idx - 1] - fi_double[idx]) * u + fi_double[idx] < np.exp(-0.5 * x * x):
                return x


@kernel
def integers(s, n):
    """``rng.integers(0, n)`` for ``1 <= n <= 2**32``: numpy's bounded Lemire
    method on 32-bit draws (the ranges a rule-base's rows and actions need)."""
    rng = np.uint32(n - 1)
    if rng == 0:
        return 0
    if n - 1 == 0xFFFFFFFF:
        return np.int64(_uint32(s[NEXT_UINT32], s[STATE]))
    excl = np.uint64(rng) + np.uint64(1)
    m = np.uint64(_uint32(s[NEXT_UINT32], s[STATE])) * excl
    leftover = m & np.uint64(0xFFFFFFFF)
    if leftover < excl:
        threshold = (np.uint64(0xFFFFFFFF) - np.uint64(rng)) % excl
        while leftover < threshold:
            m = np.uint64(_uint32(s[NEXT_UINT32], s[STATE])) * excl
            leftover = m & np.uint64(0xFFFFFFFF)
    return np.int64(m >> np.uint64(32))
