"""Moved to :mod:`ncs_des.history.guarded`; this path still works, with a DeprecationWarning."""

from ..oldpaths import forward
from . import guarded as _new

__getattr__ = forward(__name__, _new)
