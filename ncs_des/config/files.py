"""Moved to :mod:`ncs_des.textfiles`; this path still works, with a DeprecationWarning."""

from .. import textfiles as _new
from ..oldpaths import forward

__getattr__ = forward(__name__, _new)
