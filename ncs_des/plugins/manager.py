"""The plugin manager of one run, and calling its hooks fast.

:func:`build_manager` creates a fresh :class:`pluggy.PluginManager` per run
and registers a new instance of each selected plugin (stage plugins and
``[record] observers``) plus the run's own observers (the HDF5 recorder, the
progress bar).  :func:`stage_callers` and :func:`observer_caller` turn its
hooks into plain callables for the learner's and the kernel's hot paths.
"""

from __future__ import annotations

import pluggy

from . import hookspecs
from .registry import Selection
from .stages import STAGES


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


def stage_caller(pm: pluggy.PluginManager, hook_name: str):
    """A callable equivalent to ``pm.hook.<hook_name>`` for a firstresult stage.

    With exactly one implementation and no wrappers, pluggy's call reduces to
    calling that function; doing so directly saves about a microsecond per call
    (measured: 1.4 us through pluggy, 0.04 us direct), which is a tenth of a
    Woods1 step.  Wrappers (tracing, timing) keep the full pluggy path.
    """
    caller = getattr(pm.hook, hook_name)
    impls = caller.get_hookimpls()
    if len(impls) != 1 or impls[0].hookwrapper or impls[0].wrapper:
        return caller
    fn = impls[0].function
    own_args = tuple(impls[0].argnames)
    if set(own_args) == set(caller.spec.argnames):
        return fn
    return lambda **kw: fn(**{a: kw[a] for a in own_args})


def stage_callers(pm: pluggy.PluginManager) -> dict:
    """``{hook_name: callable}`` for every hook of every stage in the table."""
    return {hook: stage_caller(pm, hook) for stage in STAGES for hook in stage.hooks}


def observer_caller(pm, hook_name: str):
    """A callable equivalent to ``pm.hook.<hook_name>`` for an observer hook,
    or ``None`` if nothing observes it (the caller skips the call).

    Without wrappers, pluggy calls the implementations one after the other,
    last registered first (``get_hookimpls`` lists them in reverse call
    order); calling them directly in that order is the same, minus pluggy's
    per-call overhead (about a microsecond, and trial-end observers run every
    couple of steps in Woods1).  With a wrapper the full pluggy path is kept.
    ``pm`` is a plugin manager or its ``hook`` relay."""
    caller = getattr(getattr(pm, "hook", pm), hook_name)
    impls = caller.get_hookimpls()
    if not impls:
        return None
    if any(i.hookwrapper or i.wrapper for i in impls):
        return caller
    spec_args = set(caller.spec.argnames)
    if any(set(i.argnames) != spec_args for i in impls):
        return caller
    functions = [i.function for i in reversed(impls)]

    def call(**kwargs):
        return [fn(**kwargs) for fn in functions]

    return call


def serving(pm, hook_name: str) -> str:
    """Who answers stage ``hook_name``: ``plugin 'x' (package P), hook
    ncs_...``, to blame a bad return on (a manager not built by
    :func:`build_manager` names the plugin and its class)."""
    impls = [i for i in getattr(pm.hook, hook_name).get_hookimpls() if not (i.hookwrapper or i.wrapper)]
    if not impls:
        return f"hook {hook_name}"
    impl = impls[-1]  # the one a firstresult call asks first
    label = getattr(pm, "labels", {}).get(impl.plugin_name)
    if label is None:
        cls = type(impl.plugin)
        label = f"plugin {impl.plugin_name!r} ({cls.__module__}.{cls.__qualname__})"
    return f"{label}, hook {hook_name}"
