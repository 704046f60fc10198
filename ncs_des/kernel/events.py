"""Moved to :mod:`ncs_des.kernel.outcomes`; this path still works, with a DeprecationWarning."""

from ..oldpaths import forward
from . import outcomes as _new

__getattr__ = forward(__name__, _new)
