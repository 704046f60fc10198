"""Finding plugins, checking them against the hook specifications, and
choosing the ones a scenario selects.

Plugins come from two places: the built-ins (:data:`ncs_des.plugins.builtin.BUILTINS`,
distribution ``ncs-des``) and the ``ncs_des.plugins`` entry-point group, where
the entry point's name is the plugin's name and its object a plugin class (or
a module of hook functions).  :func:`find_plugins` inspects each one into a
:class:`PluginSpec` without creating an instance: the hooks it implements,
and any problem that makes it unusable -- an import that fails, a hook name
that is not a hook, an argument a hook's specification does not have (or a
wrapper that is not a generator: pluggy's own check, at registration, told in
one line naming the hook), a ``Params`` that is not a pydantic model, no hook
at all.

A scenario selects a plugin by name, or as ``DIST:NAME`` when two
distributions provide the same name (selecting an ambiguous bare name is an
error: nothing is shadowed silently).  :func:`choose_stages` and
:func:`choose_observers` check a selection and say what is wrong with it in
one line; :func:`select` turns a validated scenario into the
:class:`Selection` a run instantiates.
"""

from __future__ import annotations

import difflib
import functools
import inspect
import re
import warnings
from dataclasses import dataclass
from typing import Any

import pluggy
from pydantic import BaseModel

from ..entrypoints import OWN_DIST, entry_points, own_version
from ..errors import NcsError
from . import hookspecs
from .builtin import BUILTINS
from .stages import OBSERVER_HOOKS, STAGE_HOOKS, STAGES

ENTRY_POINT_GROUP = "ncs_des.plugins"
BUILTIN_DIST = OWN_DIST
#: every hook name of the contract
ALL_HOOKS = tuple(sorted(hookspecs.CATEGORY))


def _normal(dist: str) -> str:
    """A distribution name as PEP 503 compares them."""
    return re.sub(r"[-_.]+", "-", dist).lower()


@dataclass(frozen=True)
class PluginSpec:
    """One discovered plugin.

    ``obj``: the class (or module), None if it failed to load; ``hooks``: the
    hooks it implements, ``wrappers``: those it wraps; ``problem``: why it
    cannot be selected (None if it can)."""

    name: str
    dist: str
    version: str
    obj: Any = None
    hooks: frozenset = frozenset()
    wrappers: frozenset = frozenset()
    problem: str | None = None

    @property
    def ref(self) -> str:
        """``DIST:NAME``, the unambiguous way to select it."""
        return f"{self.dist}:{self.name}"

    @property
    def label(self) -> str:
        return f"plugin {self.name!r} (package {self.dist})"

    @property
    def Params(self) -> type[BaseModel] | None:
        model = getattr(self.obj, "Params", None)
        return model if isinstance(model, type) and issubclass(model, BaseModel) else None

    @property
    def stages(self) -> tuple[str, ...]:
        """The stages whose every hook it implements."""
        return tuple(s.name for s in STAGES if set(s.hooks) <= self.hooks)

    @property
    def is_observer(self) -> bool:
        """Implements observer hooks (or wraps hooks) and no stage hook."""
        return bool(self.hooks & set(OBSERVER_HOOKS) or self.wrappers) and not self.hooks & STAGE_HOOKS

    def instantiate(self, params: BaseModel | None = None):
        """The per-run instance: ``cls(params)`` with a ``Params``, ``cls()``
        without; a module is its own (stateless) plugin."""
        if inspect.ismodule(self.obj):
            return self.obj
        try:
            return self.obj(params) if self.Params is not None else self.obj()
        except Exception as exc:  # noqa: BLE001 - a plugin's constructor is third-party code
            raise NcsError(f"{self.label}: could not be created: {type(exc).__name__}: {exc}") from None


def _scratch_manager() -> pluggy.PluginManager:
    pm = pluggy.PluginManager(hookspecs.PROJECT)
    pm.add_hookspecs(hookspecs)
    return pm


def _refusal(exc: pluggy.PluginValidationError, pm: pluggy.PluginManager, attrs: dict[str, str], obj) -> str:
    """pluggy's refusal to register ``obj`` as one line naming the hook: for
    arguments the specification does not have, ``HOOK(ARGS): argument 'x' not
    in the hook's specification HOOK(SPEC ARGS)``; for anything else, pluggy's
    own words after the hook's name.  ``attrs``: hook name -> attribute."""
    text = str(exc)
    found = re.search(r"for hook '(\w+)'", text)
    hook = found.group(1) if found else None
    why = " ".join(text.splitlines()[1:] if found else text.split())
    caller = getattr(pm.hook, hook, None) if hook else None
    opts = pm.parse_hookimpl_opts(obj, attrs[hook]) if hook in attrs else None
    if hook is None or caller is None or caller.spec is None or opts is None:
        return " ".join(why.split()) or text
    impl = pluggy.HookImpl(obj, hook, getattr(obj, attrs[hook]), opts)  # pluggy's reading of its arguments
    extra = [a for a in impl.argnames if a not in caller.spec.argnames]
    if extra:
        return (f"{hook}({', '.join(impl.argnames)}): {'arguments' if len(extra) > 1 else 'argument'} "
                f"{', '.join(map(repr, extra))} not in the hook's specification "
                f"{hook}({', '.join(caller.spec.argnames)})")  # fmt: skip
    return f"{hook}: {' '.join(why.split())}"


def inspect_plugin(name: str, dist: str, version: str, obj) -> PluginSpec:
    """A :class:`PluginSpec` of ``obj``, with every problem found (no instance is made)."""
    if not (inspect.isclass(obj) or inspect.ismodule(obj)):
        return PluginSpec(name, dist, version, None, problem=(
            f"the entry point gives a {type(obj).__name__} object, not a class or a module: "
            f"point it at the class, so that each run gets its own instance"))  # fmt: skip
    pm = _scratch_manager()
    hooks: set[str] = set()
    wrappers: set[str] = set()
    problems: list[str] = []
    attrs: dict[str, str] = {}  # hook name -> the attribute implementing it
    for attr in dir(obj):
        opts = pm.parse_hookimpl_opts(obj, attr)
        if opts is None:
            continue
        hook = opts.get("specname") or attr
        caller = getattr(pm.hook, hook, None)
        if caller is None or caller.spec is None:
            close = difflib.get_close_matches(hook, ALL_HOOKS, n=1)
            problems.append(f"{attr!r} is not an ncs-des hook" + (f" (did you mean {close[0]!r}?)" if close else ""))
            continue
        attrs[hook] = attr
        (wrappers if opts.get("wrapper") or opts.get("hookwrapper") else hooks).add(hook)
    if not problems:
        try:  # the one check of the hooks' arguments and kinds: pluggy's own, at registration
            pm.register(obj, name=f"{dist}:{name}")
        except pluggy.PluginValidationError as exc:
            problems.append(_refusal(exc, pm, attrs, obj))
        except ValueError as exc:
            problems.append(" ".join(str(exc).split()))
    declared = getattr(obj, "Params", None)
    if declared is not None:
        if not (isinstance(declared, type) and issubclass(declared, BaseModel)):
            problems.append(f"its Params is {declared!r}, not a pydantic model")
        elif inspect.ismodule(obj):
            problems.append("a module plugin cannot take Params: make it a class")
    if not hooks and not wrappers and not problems:
        problems.append(f"implements no ncs-des hook (hooks are named {', '.join(ALL_HOOKS[:3])}, ...)")
    return PluginSpec(name, dist, version, obj, frozenset(hooks), frozenset(wrappers), "; ".join(problems) or None)


class Registry:
    """The discovered plugins, looked up by name or ``DIST:NAME``."""

    def __init__(self, specs):
        self.specs = tuple(specs)

    def named(self, name: str) -> list[PluginSpec]:
        return [s for s in self.specs if s.name == name]

    def collisions(self) -> dict[str, list[PluginSpec]]:
        """Names that more than one distribution provides."""
        out: dict[str, list[PluginSpec]] = {}
        for s in self.specs:
            out.setdefault(s.name, []).append(s)
        return {n: v for n, v in out.items() if len(v) > 1}

    def ref_of(self, spec: PluginSpec) -> str:
        """How to select ``spec``: its bare name, or ``DIST:NAME`` where the name is shared."""
        return spec.ref if len(self.named(spec.name)) > 1 else spec.name

    def find(self, ref: str) -> PluginSpec:
        """The plugin ``ref`` names; ``LookupError`` if none or several do."""
        dist, sep, name = ref.rpartition(":")
        candidates = [s for s in self.named(name) if not sep or _normal(s.dist) == _normal(dist)]
        if not candidates:
            raise LookupError(ref)
        if len(candidates) > 1:
            sources = " and ".join(f"{s.dist} {s.version}" for s in candidates)
            choices = " or ".join(repr(s.ref) for s in candidates)
            raise LookupError(f"plugin name {name!r} is ambiguous: {sources} both provide it; select {choices}")
        return candidates[0]


@functools.cache
def _builtin_specs() -> tuple:
    """The built-ins, inspected once per process (they cannot change)."""
    return tuple(inspect_plugin(cls.name, BUILTIN_DIST, own_version(), cls) for cls in BUILTINS)


def find_plugins(installed: bool = True) -> Registry:
    """The built-ins and, optionally, every installed entry point, each inspected
    (entry points afresh at every call: a package installed since is seen)."""
    specs = list(_builtin_specs())
    if installed:
        for ep in entry_points(ENTRY_POINT_GROUP):
            spec = PluginSpec(ep.name, ep.dist, ep.version, problem=ep.problem)
            specs.append(spec if ep.problem else inspect_plugin(ep.name, ep.dist, ep.version, ep.obj))
    return Registry(specs)


# ---------------------------------------------------------------- choosing
class ChoiceError(LookupError):
    """A selection that cannot run; ``key`` is the stage name or observer index."""

    def __init__(self, key, message: str):
        super().__init__(message)
        self.key = key


def _find(registry: Registry, ref: str, key, unknown: str) -> PluginSpec:
    try:
        spec = registry.find(ref)
    except LookupError as exc:
        raise ChoiceError(key, unknown if exc.args[0] == ref else exc.args[0]) from None
    if spec.problem:
        raise ChoiceError(key, f"{spec.label}: {spec.problem}")
    return spec


def choose_stages(choice: dict, registry: Registry) -> dict[str, PluginSpec]:
    """``{stage: plugin name}`` -> ``{stage: PluginSpec}``, checked."""
    chosen: dict[str, PluginSpec] = {}
    for stage in STAGES:
        ref = choice[stage.name]
        able = sorted(registry.ref_of(s) for s in registry.specs if not s.problem and stage.name in s.stages)
        listed = ", ".join(able) or "none"
        spec = _find(registry, ref, stage.name, f"unknown plugin {ref!r} for this stage; available: {listed}")
        if stage.name not in spec.stages:
            missing = ", ".join(h for h in stage.hooks if h not in spec.hooks)
            raise ChoiceError(stage.name, (
                f"{spec.label}: does not serve stage {stage.name!r} (it lacks {missing}); "
                f"plugins for this stage: {listed}"))  # fmt: skip
        chosen[stage.name] = spec
    for name, spec in chosen.items():
        for other in spec.stages:
            if chosen[other] is not spec:
                mine, theirs = choice[name], choice[other]
                raise ChoiceError(name, (
                    f"{spec.label}: also implements stage {other!r}, which is served by {theirs!r}; "
                    f"choose {mine!r} for both or split the plugin"))  # fmt: skip
    return chosen


def choose_observers(names, registry: Registry, stage_specs=None) -> list[PluginSpec]:
    """``[record] observers`` -> their PluginSpecs, checked (``stage_specs``:
    the stage choice, which an observer must not repeat)."""
    staged = {id(s): stage for stage, s in (stage_specs or {}).items()}
    chosen: list[PluginSpec] = []
    for i, ref in enumerate(names):
        able = sorted(registry.ref_of(s) for s in registry.specs if not s.problem and s.is_observer)
        spec = _find(registry, ref, i, f"unknown observer plugin {ref!r}; available: {', '.join(able) or 'none'}")
        if id(spec) in staged:
            raise ChoiceError(i,
                              f"{spec.label}: already serves learner.plugins.{staged[id(spec)]}, so its "
                              "observer hooks run anyway")
        if spec.hooks & STAGE_HOOKS:
            raise ChoiceError(i, (
                f"{spec.label}: implements stage hook(s) {', '.join(sorted(spec.hooks & STAGE_HOOKS))}; "
                f"select it in learner.plugins, not as an observer"))  # fmt: skip
        if not spec.is_observer:
            raise ChoiceError(i, f"{spec.label}: implements no observer hook ({', '.join(OBSERVER_HOOKS)})")
        if any(c is spec for c in chosen):
            raise ChoiceError(i, f"{spec.label}: is listed twice")
        chosen.append(spec)
    return chosen


def by_name(specs) -> dict[str, PluginSpec]:
    """``{name: spec}`` of the selected plugins (each once); ``ChoiceError`` if
    two different selected plugins share a name (their ``[params.NAME]``
    tables would clash)."""
    out: dict[str, PluginSpec] = {}
    for key, spec in specs:
        other = out.get(spec.name)
        if other is not None and other is not spec:
            raise ChoiceError(key,
                              f"{spec.label}: {other.ref} is selected too and has the same name; "
                              f"[params.{spec.name}] would be ambiguous")
        out[spec.name] = spec
    return out


@dataclass(frozen=True)
class Chosen:
    """A selected plugin with its validated parameters."""

    spec: PluginSpec
    params: BaseModel | None = None

    def instantiate(self):
        return self.spec.instantiate(self.params)

    def provenance(self) -> dict:
        return {"plugin": self.spec.name, "package": self.spec.dist, "version": self.spec.version}


@dataclass(frozen=True)
class Selection:
    """What a validated scenario selected: a plugin per stage and the observers."""

    stages: dict
    observers: tuple

    def unique(self) -> list[Chosen]:
        """Each selected plugin once (a plugin may serve several stages), stages first."""
        seen, out = set(), []
        for chosen in (*self.stages.values(), *self.observers):
            if id(chosen.spec) not in seen:
                seen.add(id(chosen.spec))
                out.append(chosen)
        return out

    def provenance(self) -> dict:
        """For the history: which plugin, of which distribution and version, served what."""
        return {
            "stages": {stage: c.provenance() for stage, c in self.stages.items()},
            "observers": [c.provenance() for c in self.observers],
        }


def select(scenario, registry: Registry | None = None) -> Selection:
    """The :class:`Selection` of a validated scenario (its choices are
    already checked; the registry is looked up again)."""
    registry = registry or find_plugins()
    stages = choose_stages(scenario.learner.plugins.model_dump(), registry)
    observers = choose_observers(scenario.record.observers, registry, stages)
    params = scenario.params

    def chosen(spec):
        return Chosen(spec, params.get(spec.name))

    return Selection({s: chosen(spec) for s, spec in stages.items()}, tuple(chosen(spec) for spec in observers))


def __getattr__(name: str):
    if name == "discover":  # its old name, against the ``discover`` stage (the GA)
        warnings.warn("ncs_des.plugins.registry.discover is now find_plugins", DeprecationWarning, stacklevel=2)
        return find_plugins
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
