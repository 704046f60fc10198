"""The one decorator every compiled kernel uses: numba's ``njit``, cached on
disk, without fast-math (so floating-point operations keep their order and
rounding), with numpy's error model (a division by zero gives inf or nan, as
in numpy, not an exception) and with bounds left unchecked (the callers pass
rows they have checked).

numba keys each cached function on its own file only, so a kernel compiled
against an older version of a kernel it calls in another module would load
stale.  The package's cache is therefore stamped with a hash of all its
sources, and dropped whole when they change (:func:`drop_stale_cache`, run
once on import)."""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import numba

F = TypeVar("F", bound=Callable[..., Any])

HERE = Path(__file__).parent
CACHE = HERE / "__pycache__"
STAMP = CACHE / "numba-sources.sha256"


def sources_hash() -> str:
    """The hash of every module of this package, and of numba's version."""
    digest = hashlib.sha256(numba.__version__.encode())
    for path in sorted(HERE.glob("*.py")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def drop_stale_cache() -> None:
    """Remove the package's cached machine code if it was compiled from other sources."""
    current = sources_hash()
    try:
        if STAMP.read_text() == current:
            return
    except OSError:
        pass
    try:
        for path in CACHE.glob("*.nb[ic]"):
            path.unlink(missing_ok=True)
        CACHE.mkdir(exist_ok=True)
        STAMP.write_text(current)
    except OSError:  # a read-only installation: numba then caches elsewhere or not at all
        pass


def kernel(fn: F) -> F:
    """``fn`` compiled to machine code on first call, cached on disk."""
    compiled: F = numba.njit(cache=True, nogil=True, error_model="numpy")(fn)  # type: ignore[assignment]
    return compiled


drop_stale_cache()
