"""How compiled code may draw from a run's numpy Generator: the cost of one call of a tiny numba
function that draws one double, four ways (why ncs_des/compiled/stream.py passes integer addresses),
and whether a compiled loop repeats numpy's matrix products (why the forward passes stay numpy).

  generator   the Generator itself as the argument (numba unboxes it on every call)
  jitclass    a jitclass holding the Generator (cheap calls, but compiled afresh in every process:
              a jitclass cannot be cached)
  ctypes      the bit generator's ctypes next_double and state address as arguments
  addresses   ncs_des.compiled.stream: the addresses as an int64 array, called through an intrinsic

Then the output layer of a forward pass, np.matmul against a plain loop and a fused multiply-add
loop, for several inputs at once (BLAS gemm) and for one (gemv).

Usage: .venv/bin/python reproduce/bench/stream_dispatch.py [--calls N] > reproduce/bench/stream-dispatch.txt
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.experimental import jitclass
from numba.extending import intrinsic

from ncs_des.compiled import stream


@numba.njit
def by_generator(rng):
    return rng.random()


@numba.njit
def by_ctypes(next_double, state):
    return next_double(state)


@numba.njit
def by_address(s):
    return stream.random(s)


@numba.njit
def by_box(box):
    return box.rng.random()


@intrinsic
def fma(typingctx, a, b, c):
    def codegen(context, builder, signature, args):
        d = ir.DoubleType()
        return builder.call(builder.module.declare_intrinsic("llvm.fma", [d], ir.FunctionType(d, [d, d, d])), args)

    return types.float64(types.float64, types.float64, types.float64), codegen


@numba.njit
def output_layer(w, h, fused):
    """(k, n_out, H + 1) weights (bias last) times (k, H, U) activations, summed in order."""
    k, n_out, width = w.shape
    out = np.empty((k, n_out, h.shape[2]))
    for r in range(k):
        for o in range(n_out):
            for u in range(h.shape[2]):
                s = 0.0
                for j in range(width - 1):
                    s = fma(w[r, o, j], h[r, j, u], s) if fused else s + w[r, o, j] * h[r, j, u]
                out[r, o, u] = s + w[r, o, width - 1]
    return out


def per_call(fn, *args, calls: int) -> float:
    fn(*args)
    t = time.perf_counter()
    for _ in range(calls):
        fn(*args)
    return (time.perf_counter() - t) / calls * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--calls", type=int, default=100_000, help="calls timed per way (default 100,000)")
    calls = ap.parse_args().calls
    rng = np.random.default_rng(1)

    class Box:
        def __init__(self, rng):
            self.rng = rng

    box_type = jitclass([("rng", numba.typeof(rng))])(Box)
    print("# .venv/bin/python reproduce/bench/stream_dispatch.py > reproduce/bench/stream-dispatch.txt")
    print(f"# reproduce/bench/stream-dispatch.txt: numba {numba.__version__}, numpy {np.__version__}; "
          f"microseconds per call, {calls:,} calls each")
    c = rng.bit_generator.ctypes
    t = time.perf_counter()

    @numba.njit
    def make(r):
        return box_type(r)

    box = make(rng)
    built = time.perf_counter() - t
    for name, fn, args in (("generator", by_generator, (rng,)), ("jitclass", by_box, (box,)),
                           ("ctypes", by_ctypes, (c.next_double, c.state_address)),
                           ("addresses", by_address, (stream.stream_of(rng),))):  # fmt: skip
        print(f"{name:10s} {per_call(fn, *args, calls=calls):6.2f} us")
    print(f"(the jitclass: {built:.2f} s to compile its constructor in this process, every process)")
    gen = np.random.default_rng(0)
    print("# the output layer: values that differ from np.matmul, of all")
    for k, n_out, hidden, inputs in ((1000, 9, 4, 16), (2, 9, 4, 16), (1000, 3, 4, 1), (50, 3, 4, 1)):
        w, h = gen.uniform(-1, 1, (k, n_out, hidden + 1)), gen.uniform(0, 1, (k, hidden, inputs))
        ref = np.matmul(w[:, :, :hidden], h) + w[:, :, hidden:]
        plain, fused = output_layer(w, h, False), output_layer(w, h, True)
        print(f"k={k} n_out={n_out} H={hidden} inputs={inputs} ({'gemm' if inputs > 1 else 'gemv'}): "
              f"plain loop {(plain != ref).sum()}, fused multiply-add loop {(fused != ref).sum()}, of {ref.size}")


if __name__ == "__main__":
    main()
