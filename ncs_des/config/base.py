"""Moved to :mod:`ncs_des.strict`; this path still works, with a DeprecationWarning."""

from .. import strict as _new
from ..oldpaths import forward

__getattr__ = forward(__name__, _new)
