"""The plugin manager of one run.

:func:`build_manager` creates a fresh :class:`pluggy.PluginManager` per run
and registers a new instance of each selected plugin (stage plugins and
``[record] observers``) plus the run's own observers (the HDF5 recorder, the
progress bar).  Its hooks are called through :class:`~.calling.Hooks`
(``stage_caller``, ``stage_callers`` and ``observer_caller``, the former way,
remain as deprecated aliases of it).
"""

from __future__ import annotations

import warnings

import pluggy

from . import hookspecs
from .calling import Hooks
from .registry import Selection


class RunManager(pluggy.PluginManager):
    """A run's plugin manager: also knows, for :func:`serving`, the package
    each registered plugin came from (``labels``: name -> ``plugin 'x' (package P)``)."""

    def __init__(self, project_name: str):
        super().__init__(project_name)
        self.labels: dict[str, str] = {}


def build_manager(selection: Selection | None = None, observers=()) -> pluggy.PluginManager:
    """A fresh manager with new instances of the selected plugins, and the
    given observer objects (already instances)."""
    pm = RunManager(hookspecs.PROJECT)
    pm.add_hookspecs(hookspecs)
    if selection is not None:
        for chosen in selection.unique():
            pm.register(chosen.instantiate(), name=chosen.spec.name)
            pm.labels[chosen.spec.name] = chosen.spec.label
    for obs in observers:
        pm.register(obs, name=getattr(obs, "name", None))
    pm.check_pending()
    return pm


def _deprecated(old: str, new: str) -> None:
    warnings.warn(f"ncs_des.plugins.manager.{old} is deprecated; use ncs_des.plugins.calling.{new}", DeprecationWarning,
                  stacklevel=3)


def stage_caller(pm: pluggy.PluginManager, hook_name: str):
    """Deprecated: ``Hooks(pm).stage(hook_name)``."""
    _deprecated("stage_caller", "Hooks(pm).stage(hook_name)")
    return Hooks(pm).stage(hook_name)


def stage_callers(pm: pluggy.PluginManager) -> dict:
    """Deprecated: ``Hooks(pm).stages()``."""
    _deprecated("stage_callers", "Hooks(pm).stages()")
    return Hooks(pm).stages()


def observer_caller(pm, hook_name: str):
    """Deprecated: ``Hooks(pm).observer(hook_name)``."""
    _deprecated("observer_caller", "Hooks(pm).observer(hook_name)")
    return Hooks(pm).observer(hook_name)


def serving(pm, hook_name: str) -> str:
    """Who answers stage ``hook_name`` (:meth:`~.calling.Hooks.serving`)."""
    return Hooks(pm).serving(hook_name)
