"""The compiled arithmetic of the built-in stages (numba, cached on disk).

Each module holds the kernels of one concept, as ``@njit(cache=True)``
functions on plain arrays and numbers: the built-in plugins call them one
stage at a time, and :mod:`.step` calls the same functions as one compiled
step when every stage of a run is built in.  They repeat numpy's arithmetic
operation for operation (numpy's pairwise sums, its random streams), so a
compiled stage gives the same bits as the numpy code it replaced.

The machine code is compiled on a machine's first use and cached beside the
modules (``__pycache__``); later processes load it in milliseconds.
"""
