"""Old import paths that still work: a module that moved leaves a shim behind.

A shim module is one line, ``__getattr__ = forward(__name__, new_module)``:
every name asked of the old path is the new module's object (the same
class, function or constant), given with a :class:`DeprecationWarning` that
names the new path.  Nothing is imported on the way but the new module, which
the shim imports at its top (so the layers check sees the dependency).
"""

from __future__ import annotations

import sys
import warnings
from types import ModuleType


def forward(old: str, new: ModuleType):
    """A module ``__getattr__`` for the old path ``old``, answering from ``new``."""

    def __getattr__(name: str):
        if name.startswith("__"):  # the import system's own questions (__path__, __file__ ...)
            raise AttributeError(f"module {old!r} has no attribute {name!r}")
        try:
            value = getattr(new, name)
        except AttributeError:
            raise AttributeError(f"module {old!r} has no attribute {name!r}") from None
        warnings.warn(f"{old} moved to {new.__name__}: import {name} from {new.__name__}", DeprecationWarning,
                      stacklevel=2)
        return value

    return __getattr__


def renamed(module: str, names: dict[str, str]):
    """A module ``__getattr__`` for names that were renamed within ``module``:
    ``names`` maps each old name to the new one, answered (the same object)
    with a :class:`DeprecationWarning`."""

    def __getattr__(name: str):
        if name not in names:
            raise AttributeError(f"module {module!r} has no attribute {name!r}")
        warnings.warn(f"{module}.{name} is now {names[name]}", DeprecationWarning, stacklevel=2)
        return getattr(sys.modules[module], names[name])

    return __getattr__
