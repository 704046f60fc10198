"""What ``ncs-des plugins`` prints: every stage with the plugins that can serve
it and their parameters, the observers, the world kinds, shared names, and
what cannot be used, and why."""

from __future__ import annotations

import textwrap
import types
import typing

from pydantic import BaseModel

from ..plugins.registry import PluginSpec, Registry
from ..plugins.stages import STAGES

#: a constraint's (attribute, symbol) in the order they are shown
_BOUNDS = (("ge", ">="), ("gt", ">"), ("le", "<="), ("lt", "<"))
_PLURAL = {"float": "floats", "int": "ints", "bool": "booleans", "str": "strings"}
_NAMES = {"float": "float", "int": "int", "bool": "bool", "str": "text", "NoneType": "none", "Any": "any value"}


def _bounds(metadata) -> str:
    """``in [0, 1]``, ``> 0``, ``>= 1``... of annotated-types constraints (others, such as validators, say nothing)."""
    found = {}
    for item in metadata:
        for attr, _ in _BOUNDS:
            if getattr(item, attr, None) is not None:
                found[attr] = getattr(item, attr)
    low = next(((a, found[a]) for a in ("ge", "gt") if a in found), None)
    high = next(((a, found[a]) for a in ("le", "lt") if a in found), None)
    if low and high and abs(high[1]) < 1e15:  # (a top of 1e100 is an overflow guard, not a range)
        return f"in {'[' if low[0] == 'ge' else '('}{low[1]:g}, {high[1]:g}{']' if high[0] == 'le' else ')'}"
    shown = [low] if low else [high] if high and abs(high[1]) < 1e15 else []
    return " ".join(f"{dict(_BOUNDS)[a]} {v:g}" for a, v in shown)


def _type_name(annotation, metadata=()) -> str:
    """A parameter's type for people: ``float in [0, 1]``, ``list of 2 floats``, ``'linear' | 'log'``,
    ``whole number >= 1``, ``float | none``; pydantic's ``Annotated`` wrappers unwrapped."""
    origin = typing.get_origin(annotation)
    if origin is typing.Annotated:
        base, *extra = typing.get_args(annotation)
        return _type_name(base, [*metadata, *extra])
    bounds = _bounds(metadata)
    if origin is None:
        name = getattr(annotation, "__name__", None) or str(annotation).removeprefix("typing.")
        if isinstance(annotation, type) and issubclass(annotation, BaseModel):
            name = "table"
        name = _NAMES.get(name, name)
        return f"{name} {bounds}".strip()
    args = typing.get_args(annotation)
    if origin is typing.Literal:
        return " | ".join(repr(a) for a in args)
    if origin in (typing.Union, types.UnionType):
        return " | ".join(_type_name(a, () if a is type(None) else metadata) for a in args)
    if origin in (tuple, list):
        if origin is tuple and len(args) == 2 and args[1] is Ellipsis:
            return f"list of {_many(args[0])}"
        if origin is list:
            return f"list of {_many(args[0])}"
        if len(set(map(str, args))) == 1:
            return f"list of {len(args)} {_many(args[0])}"
        return "[" + ", ".join(_type_name(a) for a in args) + "]"
    if origin is dict:
        return f"table of {_type_name(args[1])}" if args else "table"
    return f"{getattr(origin, '__name__', origin)}[{', '.join(_type_name(a) for a in args)}]"


def _many(annotation) -> str:
    """The plural of an element type: ``floats``, ``floats in [0, 1]``."""
    one = _type_name(annotation)
    word, _, rest = one.partition(" ")
    return f"{_PLURAL[word]} {rest}".strip() if word in _PLURAL else f"({one})"


def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if value is None:
        return "(none)"
    if isinstance(value, str):
        return f'"{value}"'
    return repr(value)


#: a listing line longer than this puts its description on the lines below, wrapped
LINE = 120


def param_lines(spec: PluginSpec, indent: str = "      ") -> list[str]:
    """One line per parameter: ``params.NAME.KEY  TYPE = DEFAULT  doc``."""
    return field_lines(spec.Params, f"params.{spec.name}.", indent)


def field_lines(model, prefix: str, indent: str = "      ", skip=()) -> list[str]:
    """One line per field of pydantic ``model``: ``PREFIX.KEY  TYPE = DEFAULT  doc``, columns aligned;
    a line longer than :data:`LINE` has its doc wrapped on the lines below it."""
    if model is None:
        return []
    rows = []
    for key, field in model.model_fields.items():
        if key in skip:
            continue
        default = "(required)" if field.is_required() else _toml(field.get_default(call_default_factory=True))
        rows.append((f"{prefix}{field.alias or key}", f"{_type_name(field.annotation, field.metadata)} = {default}",
                     field.description or ""))  # fmt: skip
    if not rows:
        return []
    width = max(len(r[0]) for r in rows)
    middle = max(len(r[1]) for r in rows)
    lines = []
    for a, b, c in rows:
        line = f"{indent}{a:<{width}}  {b:<{middle}}  {c}".rstrip()
        if len(line) <= LINE:
            lines.append(line)
            continue
        lines.append(f"{indent}{a:<{width}}  {b}")
        lines += textwrap.wrap(c, LINE, initial_indent=indent + "    ", subsequent_indent=indent + "    ")
    return lines


def _change_kinds(cls) -> str:
    kinds = [m.model_fields["kind"].annotation.__args__[0] for m in cls.changes]
    return "changes " + ", ".join(kinds) if kinds else "no changes"


def format_plugins(registry: Registry, worlds: dict | None = None) -> str:
    """The listing of ``registry`` and of the world kinds ``worlds``
    (:func:`ncs_des.worlds.world_kinds`)."""
    worlds = worlds or {}
    usable = [s for s in registry.specs if not s.problem]
    shared = registry.collisions()
    lines = ["Stages ([learner.plugins] STAGE = NAME; * the default):"]
    for stage in STAGES:
        lines.append(f"  {stage.name}: {stage.doc}")
        for spec in sorted((s for s in usable if stage.name in s.stages), key=lambda s: (s.name, s.dist)):
            mark = " *" if spec.name == stage.default and spec.dist == "ncs-des" else ""
            lines.append(f"    {registry.ref_of(spec) + mark:<34} {spec.dist} {spec.version}")
            if stage.name == spec.stages[0]:  # parameters once, under the first stage it serves
                lines += param_lines(spec)
    observers = sorted((s for s in usable if s.is_observer), key=lambda s: (s.name, s.dist))
    lines.append("Observers ([record] observers = [NAME, ...]):")
    if not observers:
        lines.append("    (none installed)")
    for spec in observers:
        hooks = ", ".join(sorted(spec.hooks | spec.wrappers))
        line = f"    {registry.ref_of(spec):<34} {spec.dist} {spec.version}  ({hooks})"
        if len(line) > LINE:  # the hooks on lines of their own
            line = f"    {registry.ref_of(spec):<34} {spec.dist} {spec.version}"
            lines.append(line)
            lines += textwrap.wrap(f"({hooks})", LINE, initial_indent=" " * 8, subsequent_indent=" " * 9)
        else:
            lines.append(line)
        lines += param_lines(spec)
    lines.append("World kinds ([world] kind = NAME):")
    for kind, found in sorted(worlds.items()):
        for w in found:
            if w.problem is None and len(found) == 1:
                lines.append(f"    {kind} ({w.dist} {w.version}): {_change_kinds(w.cls)}")
                lines += field_lines(getattr(w.cls, "Config", None), "world.", skip=("kind",))
    if shared:
        lines.append("Shared names (select one as DIST:NAME; the bare name is refused):")
        for name, specs in sorted(shared.items()):
            lines.append(f"    {name}: " + ", ".join(f"{s.ref} ({s.version})" for s in specs))
    partial = [s for s in usable if not s.stages and not s.is_observer]
    broken = [s for s in registry.specs if s.problem]
    bad_worlds = [(k, w) for k, found in sorted(worlds.items()) for w in found if w.problem or len(found) > 1]
    if broken or partial or bad_worlds:
        lines.append("Not usable:")
        for kind, w in bad_worlds:
            why = w.problem or f"the kind is also provided by {', '.join(o.dist for o in worlds[kind] if o is not w)}"
            lines.append(f"    world kind {kind!r} (package {w.dist}) {w.version}: {why}")
        for spec in broken:
            lines.append(f"    {spec.label} {spec.version}: {spec.problem}")
        for spec in partial:
            lines.append(
                f"    {spec.label} {spec.version}: implements {', '.join(sorted(spec.hooks))}, "
                f"which is no whole stage (see the stage table in docs/plugins.md)"
            )
    return "\n".join(lines)
