"""Finding plugins, choosing one per stage, and calling stages fast.

Plugins come from two places: the built-ins (:mod:`ncs_des.plugins.builtin`)
and the ``ncs_des.plugins`` entry-point group, where the entry-point name is
the plugin's name and the object is a plugin instance, a class (instantiated
without arguments) or a module.  A scenario's ``[learner.plugins]`` table names,
per stage, which plugin serves it; :func:`build_manager` registers exactly
those (plus observers) in a fresh :class:`pluggy.PluginManager` for the run.

A plugin serves stages by implementing their hooks (:data:`STAGES`).  It may
serve several stages, but it is registered for a run only if the scenario
chose it for every stage whose hooks it implements -- otherwise two
implementations would answer one ``firstresult`` hook.
"""

from __future__ import annotations

import importlib.metadata
import inspect

import pluggy

from ..errors import ScenarioError
from . import hookspecs

ENTRY_POINT_GROUP = "ncs_des.plugins"

#: stage name -> the hooks a plugin implements to serve it (all required).
STAGES = {
    "representation": ("ncs_gene_specs", "ncs_forward"),
    "match": ("ncs_match", "ncs_n_outputs"),
    "cover": ("ncs_cover",),
    "select_action": ("ncs_select_action",),
    "continuation": ("ncs_continue",),
    "reinforce": ("ncs_reinforce",),
    "discover": ("ncs_discover",),
    "select_parents": ("ncs_select_parents",),
    "mutate": ("ncs_mutate",),
    "constructivism": ("ncs_construct",),
    "delete": ("ncs_select_deletion",),
}

OBSERVER_HOOKS = ("ncs_run_start", "ncs_step", "ncs_trial_end", "ncs_change", "ncs_run_end")


def _hook_names(plugin) -> set:
    """Names of the ``ncs_*`` hooks a plugin object implements."""
    names = set()
    for attr in dir(plugin):
        if not attr.startswith("ncs_"):
            continue
        fn = getattr(plugin, attr, None)
        if callable(fn) and hasattr(fn, hookspecs.PROJECT + "_impl"):
            names.add(attr)
    return names


def stages_of(plugin) -> list:
    """The stages whose every hook ``plugin`` implements."""
    hooks = _hook_names(plugin)
    return [s for s, needed in STAGES.items() if set(needed) <= hooks]


def _instantiate(obj):
    return obj() if inspect.isclass(obj) else obj


def available_plugins(entry_points: bool = True) -> dict:
    """``{name: plugin}`` for the built-ins and, optionally, installed entry points.

    An entry point that fails to import is reported by name rather than
    crashing every run that does not use it.
    """
    from . import builtin

    found = {p.name: p for p in builtin.PLUGINS}
    if entry_points:
        for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
            try:
                found[ep.name] = _instantiate(ep.load())
            except Exception as exc:  # noqa: BLE001 - report, do not crash
                found[ep.name] = _Broken(ep.name, f"{type(exc).__name__}: {exc}")
    return found


class _Broken:
    """Stands in for an entry point that could not be loaded."""

    def __init__(self, name, why):
        self.name = name
        self.why = why


def resolve(choice: dict, plugins: dict, where: str = "learner.plugins") -> dict:
    """Map ``{stage: plugin_name}`` to ``{stage: plugin}``, checking each.

    Raises :class:`ScenarioError` naming the key, the bad name and the
    plugins available for that stage.
    """
    chosen = {}
    for stage, name in choice.items():
        if stage not in STAGES:
            raise ScenarioError(f"{where}.{stage}: unknown stage; stages are {', '.join(STAGES)}")
        able = sorted(n for n, p in plugins.items() if not isinstance(p, _Broken) and stage in stages_of(p))
        plugin = plugins.get(name)
        if isinstance(plugin, _Broken):
            raise ScenarioError(f"{where}.{stage}: plugin {name!r} failed to load ({plugin.why})")
        if plugin is None or stage not in stages_of(plugin):
            raise ScenarioError(
                f"{where}.{stage}: unknown plugin {name!r} for this stage; available: {', '.join(able) or 'none'}"
            )
        chosen[stage] = plugin
    for stage, plugin in chosen.items():
        for other in stages_of(plugin):
            if other in chosen and chosen[other] is not plugin:
                mine, theirs = choice[stage], choice[other]
                raise ScenarioError(
                    f"{where}.{stage}: plugin {mine!r} also implements stage {other!r}, "
                    f"which is served by {theirs!r}; choose {mine!r} for both or split the plugin"
                )
    return chosen


def build_manager(chosen: dict, observers=()) -> pluggy.PluginManager:
    """A fresh manager with the chosen stage plugins and the observers."""
    pm = pluggy.PluginManager(hookspecs.PROJECT)
    pm.add_hookspecs(hookspecs)
    for plugin in {id(p): p for p in chosen.values()}.values():
        pm.register(plugin, name=getattr(plugin, "name", None))  # a module plugin: pluggy names it
    for obs in observers:
        pm.register(obs, name=getattr(obs, "name", None))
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
    if len(impls) != 1 or impls[0].hookwrapper or getattr(impls[0], "wrapper", False):
        return caller
    fn = impls[0].function
    spec_args = set(caller.spec.argnames)
    own_args = tuple(impls[0].argnames)
    if set(own_args) == spec_args:
        return fn
    return lambda **kw: fn(**{a: kw[a] for a in own_args})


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
    if any(i.hookwrapper or getattr(i, "wrapper", False) for i in impls):
        return caller
    spec_args = set(caller.spec.argnames)
    if any(set(i.argnames) != spec_args for i in impls):
        return caller
    functions = [i.function for i in reversed(impls)]

    def call(**kwargs):
        return [fn(**kwargs) for fn in functions]

    return call
