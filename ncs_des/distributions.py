"""Moved to :mod:`ncs_des.entrypoints`; this path still works, with a DeprecationWarning."""

from . import entrypoints as _new
from .oldpaths import forward

__getattr__ = forward(__name__, _new)
