"""Moved to :mod:`ncs_des.rulebase`; this path still works, with a DeprecationWarning."""

from .. import rulebase as _new
from ..oldpaths import forward

__getattr__ = forward(__name__, _new)
