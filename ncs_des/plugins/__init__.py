"""Hook specifications, the plugin manager, and the built-in NCS plugins."""

from .hookspecs import hookimpl, hookspec
from .manager import STAGES, available_plugins

__all__ = ["hookimpl", "hookspec", "STAGES", "available_plugins"]
