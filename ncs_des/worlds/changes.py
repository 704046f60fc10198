"""Moved to :mod:`ncs_des.kernel.changes`; this path still works, with a DeprecationWarning."""

from ..kernel import changes as _new
from ..oldpaths import forward

__getattr__ = forward(__name__, _new)
