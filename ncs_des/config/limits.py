"""Moved to :mod:`ncs_des.limits`; this path still works, with a DeprecationWarning."""

from .. import limits as _new
from ..oldpaths import forward

__getattr__ = forward(__name__, _new)
