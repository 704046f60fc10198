"""The plugin manager of one run.

:func:`build_manager` creates a fresh :class:`pluggy.PluginManager` per run
and registers a new instance of each selected plugin (stage plugins and
``[record] observers``) plus the run's own observers (the HDF5 recorder, the
progress bar).  Its stages are called through :class:`~.calling.Stages`,
its other hooks through :class:`~.calling.Hooks`.
"""

from __future__ import annotations

import pluggy

from . import hookspecs
from .builtin import BUILTINS
from .calling import Hooks
from .registry import BUILTIN_DIST, Selection


class RunManager(pluggy.PluginManager):
    """A run's plugin manager: also knows, for :func:`serving`, the package
    each registered plugin came from (``labels``: name -> ``plugin 'x' (package P)``),
    and which are built-in plugins (``builtins``: their names; their stages
    are trusted, :class:`~.calling.Stages`)."""

    def __init__(self, project_name: str):
        super().__init__(project_name)
        self.labels: dict[str, str] = {}
        self.builtins: set[str] = set()


def build_manager(selection: Selection | None = None, observers=()) -> pluggy.PluginManager:
    """A fresh manager with new instances of the selected plugins, and the
    given observer objects (already instances)."""
    pm = RunManager(hookspecs.PROJECT)
    pm.add_hookspecs(hookspecs)
    if selection is not None:
        for chosen in selection.unique():
            pm.register(chosen.instantiate(), name=chosen.spec.name)
            pm.labels[chosen.spec.name] = chosen.spec.label
            if chosen.spec.dist == BUILTIN_DIST and chosen.spec.obj in BUILTINS:
                pm.builtins.add(chosen.spec.name)
    for obs in observers:
        pm.register(obs, name=getattr(obs, "name", None))
    pm.check_pending()
    return pm


def serving(pm, hook_name: str) -> str:
    """Who answers stage ``hook_name`` (:meth:`~.calling.Hooks.serving`)."""
    return Hooks(pm).serving(hook_name)
