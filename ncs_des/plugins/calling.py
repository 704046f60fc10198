"""Calling a run's hooks: :class:`Stages`, the learner's one way to call a
stage, and :class:`Hooks`, the caller of every other hook.

Each category of hook (:data:`ncs_des.plugins.hookspecs.CATEGORY`) is called
its own way:

* a **stage** hook (``firstresult``, one implementation: the plugin chosen for
  the stage) is an attribute of :class:`Stages`, typed by its
  :mod:`~.signatures` Protocol (``stages.forward(learner=..., genes=...,
  hidden=..., inputs=...)``): the learner holds one, ``learner.stages``, and a
  plugin calls another stage through it.  With exactly one implementation and
  no wrapper, that callable *is* the implementation's function
  (:meth:`Hooks.stage`; or a small adapter passing only the arguments it
  takes): pluggy's call reduces to calling it, and calling it directly saves
  about a microsecond per call (measured: 1.4 us through pluggy, 0.04 us
  direct), which is a tenth of a Woods1 step.  A stage served (or wrapped) by
  a plugin that is not a built-in is the checked call of :mod:`.checked`,
  chosen when the run is built: the built-ins are trusted.
* an **observer** hook: :meth:`Hooks.observer` gives a callable that calls
  every implementation, last registered first (pluggy's order), or ``None``
  if nothing observes it; without wrappers it calls the functions directly,
  for the same saving (trial-end observers run every couple of steps in
  Woods1).  :meth:`Hooks.notify` calls an observer hook once, now.
* a **state**, **traits** or **validation** hook is called plugin by
  plugin, each answer kept apart and blamed on its plugin:
  :meth:`Hooks.each` gives one :class:`PluginCall` per implementing plugin.
  These run through pluggy (a rare call: a checkpoint, the learner's
  construction, validation), so wrappers and pluggy's tracing see them.

Wrappers (``@hookimpl(wrapper=True)`` or ``hookwrapper=True``, e.g. a timer
or a trace) are supported on every hook: a hook that has one keeps pluggy's
full path, for that hook only (the others stay fast).  A wrapper of a
plugin-by-plugin hook wraps each plugin's call, and sees that plugin's answer
alone (a list of one, or of none when it answered None).  The direct path
bypasses pluggy's own call tracing (``pm.trace``): to watch a fast hook,
wrap it.
"""

from __future__ import annotations

from collections.abc import Callable, Collection
from typing import Any

import pluggy

from . import hookspecs
from .checked import CHECKS, checked
from .signatures import (
    Construct,
    Continue,
    Cover,
    Discover,
    Forward,
    GeneSpecs,
    Match,
    Mutate,
    NOutputs,
    Reinforce,
    SelectAction,
    SelectDeletion,
    SelectParents,
)

#: the categories called plugin by plugin (:meth:`Hooks.each`)
_APART = (hookspecs.STATE, hookspecs.TRAITS, hookspecs.VALIDATION)


def _plain(impls) -> list:
    """The implementations that are not wrappers (in pluggy's list order)."""
    return [i for i in impls if not (i.hookwrapper or i.wrapper)]


class PluginCall:
    """One plugin's implementation of a plugin-by-plugin hook.

    ``name``: the plugin's registered name; ``plugin``: the plugin object.
    Calling it with the hook's arguments (by keyword, all of them) calls that
    implementation alone, with every wrapper of the hook around it, through
    pluggy, and returns its answer (None when it answered None)."""

    def __init__(self, pm: pluggy.PluginManager, hook_name: str, impl):
        self.name: str = impl.plugin_name
        self.plugin: object = impl.plugin
        hook = getattr(pm.hook, hook_name)
        others = [i.plugin for i in _plain(hook.get_hookimpls()) if i is not impl]
        self._call = pm.subset_hook_caller(hook_name, others)

    def __call__(self, **kwargs) -> Any:
        answers = self._call(**kwargs)  # pluggy leaves out a None answer
        return answers[0] if answers else None


class Hooks:
    """The hooks of one run's plugin manager ``pm`` (any
    :class:`pluggy.PluginManager` with the ncs-des hookspecs), called as
    their category asks.  It holds nothing but ``pm``: the callables it
    gives reflect the plugins registered when they are asked for."""

    def __init__(self, pm: pluggy.PluginManager):
        self.pm = pm

    def _caller(self, hook_name: str, *categories: str) -> pluggy.HookCaller:
        """pluggy's caller of ``hook_name``; a ValueError if the hook is not of one of ``categories``."""
        category = hookspecs.CATEGORY.get(hook_name)
        if category not in categories:
            what = f"of category {category!r}" if category else "not an ncs-des hook"
            raise ValueError(f"{hook_name} is {what}; this way calls {' or '.join(map(repr, categories))} hooks")
        return getattr(self.pm.hook, hook_name)

    def stage(self, hook_name: str) -> Callable[..., Any]:
        """A callable equivalent to ``pm.hook.<hook_name>`` for a stage hook
        (arguments by keyword): the implementation's own function when it is
        the only one and nothing wraps it, else pluggy's caller."""
        caller = self._caller(hook_name, hookspecs.STAGE)
        impls = caller.get_hookimpls()
        if len(impls) != 1 or impls[0].hookwrapper or impls[0].wrapper:
            return caller
        fn = impls[0].function
        own_args = tuple(impls[0].argnames)
        if caller.spec is not None and set(own_args) == set(caller.spec.argnames):
            return fn
        return lambda **kw: fn(**{a: kw[a] for a in own_args})

    def trusted(self, hook_name: str) -> bool:
        """Whether every implementation of stage ``hook_name`` (wrappers
        included) is a built-in plugin's: the manager's ``builtins`` names
        them (:func:`~.manager.build_manager`; a manager without, none)."""
        builtins: Collection[str] = getattr(self.pm, "builtins", ())
        impls = self._caller(hook_name, hookspecs.STAGE).get_hookimpls()
        return all(i.plugin_name in builtins for i in impls)

    def observer(self, hook_name: str) -> Callable[..., list] | None:
        """A callable equivalent to ``pm.hook.<hook_name>`` for an observer
        hook, or ``None`` if nothing observes it (the caller skips the call).

        Without wrappers, pluggy calls the implementations one after the
        other, last registered first (``get_hookimpls`` lists them in reverse
        call order); calling them directly in that order is the same, minus
        pluggy's per-call overhead.  With a wrapper, or an implementation
        taking only some of the arguments, pluggy's caller is returned."""
        caller = self._caller(hook_name, hookspecs.OBSERVER)
        impls = caller.get_hookimpls()
        if not impls:
            return None
        if any(i.hookwrapper or i.wrapper for i in impls):
            return caller
        spec_args = set(caller.spec.argnames) if caller.spec is not None else None
        if any(set(i.argnames) != spec_args for i in impls):
            return caller
        functions = [i.function for i in reversed(impls)]

        def call(**kwargs):
            return [fn(**kwargs) for fn in functions]

        return call

    def notify(self, hook_name: str, **kwargs) -> None:
        """Call observer hook ``hook_name`` now, on every plugin that implements it."""
        call = self.observer(hook_name)
        if call is not None:
            call(**kwargs)

    def each(self, hook_name: str) -> list[PluginCall]:
        """One :class:`PluginCall` per plugin implementing ``hook_name``
        (wrappers aside), in pluggy's list order: registration order, with
        ``tryfirst`` ones last and ``trylast`` ones first.  For a state,
        traits or validation hook."""
        caller = self._caller(hook_name, *_APART)
        return [PluginCall(self.pm, hook_name, impl) for impl in _plain(caller.get_hookimpls())]

    def serving(self, hook_name: str) -> str:
        """Who answers stage ``hook_name``: ``plugin 'x' (package P), hook
        ncs_...``, to blame a bad return on (a manager without ``labels``,
        i.e. not built by :func:`~.manager.build_manager`, names the plugin
        and its class)."""
        impls = _plain(self._caller(hook_name, hookspecs.STAGE).get_hookimpls())
        if not impls:
            return f"hook {hook_name}"
        impl = impls[-1]  # the one a firstresult call asks first
        label = getattr(self.pm, "labels", {}).get(impl.plugin_name)
        if label is None:
            cls = type(impl.plugin)
            label = f"plugin {impl.plugin_name!r} ({cls.__module__}.{cls.__qualname__})"
        return f"{label}, hook {hook_name}"


#: ``{stage hook: its attribute on Stages}``: the hook's name without ``ncs_``
#: (``continue_`` for ``ncs_continue``, ``continue`` being a Python keyword)
ATTRIBUTE: dict[str, str] = {
    hook: hook.removeprefix("ncs_") + ("_" if hook == "ncs_continue" else "")
    for hook in hookspecs.hooks_of(hookspecs.STAGE)
}


class Stages:
    """The stages of one run, each the one callable the learner (and a plugin,
    through ``learner.stages``) calls it by, typed by its hookspec
    (:mod:`.signatures`), arguments by keyword.

    Built once, from the run's plugin manager ``pm`` (or its :class:`Hooks`)
    as the registry filled it from the scenario: each is :meth:`Hooks.stage`
    (the implementation's own function when nothing wraps it), and for a
    stage not served by built-ins alone, its checked call (:mod:`.checked`).
    ``checked``: the hooks whose calls are checked (those of :data:`.checked.CHECKS`
    that a third-party plugin serves or wraps)."""

    gene_specs: GeneSpecs
    forward: Forward
    match: Match
    n_outputs: NOutputs
    cover: Cover
    select_action: SelectAction
    continue_: Continue
    reinforce: Reinforce
    discover: Discover
    select_parents: SelectParents
    mutate: Mutate
    construct: Construct
    select_deletion: SelectDeletion

    def __init__(self, pm: pluggy.PluginManager | Hooks):
        hooks = pm if isinstance(pm, Hooks) else Hooks(pm)
        self.checked: frozenset[str] = frozenset(h for h in ATTRIBUTE if h in CHECKS and not hooks.trusted(h))
        for hook, attribute in ATTRIBUTE.items():
            call = hooks.stage(hook)
            setattr(self, attribute, checked(hook, call, hooks.serving(hook)) if hook in self.checked else call)
