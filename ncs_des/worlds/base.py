"""Moved to :mod:`ncs_des.kernel.world`; this path still works, with a DeprecationWarning."""

from ..kernel import world as _new
from ..oldpaths import forward

__getattr__ = forward(__name__, _new)
