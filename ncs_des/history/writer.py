"""Moved to :mod:`ncs_des.history.segments`; this path still works, with a DeprecationWarning."""

from ..oldpaths import forward
from . import segments as _new

__getattr__ = forward(__name__, _new)
