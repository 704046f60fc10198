"""What ``ncs-des plugins`` prints: every stage with the plugins that can serve
it and their parameters, the observers, the world kinds, shared names, and
what cannot be used, and why."""

from __future__ import annotations

import typing

from ..plugins.registry import PluginSpec, Registry
from ..plugins.stages import STAGES


def _type_name(annotation) -> str:
    origin = typing.get_origin(annotation)
    if origin is None:
        return getattr(annotation, "__name__", str(annotation))
    args = [_type_name(a) for a in typing.get_args(annotation)]
    if origin is tuple:
        return "[" + ", ".join(args) + "]"
    if origin is typing.Literal:
        return " | ".join(repr(a) for a in typing.get_args(annotation))
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        return " | ".join(args)
    return f"{getattr(origin, '__name__', origin)}[{', '.join(args)}]"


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


def param_lines(spec: PluginSpec, indent: str = "      ") -> list[str]:
    """One line per parameter: ``params.NAME.KEY  TYPE = DEFAULT  doc``."""
    model = spec.Params
    if model is None:
        return []
    rows = []
    for key, field in model.model_fields.items():
        default = "(required)" if field.is_required() else _toml(field.get_default(call_default_factory=True))
        rows.append((f"params.{spec.name}.{field.alias or key}", f"{_type_name(field.annotation)} = {default}", field.description or ""))
    width = max(len(r[0]) for r in rows)
    middle = max(len(r[1]) for r in rows)
    return [f"{indent}{a:<{width}}  {b:<{middle}}  {c}".rstrip() for a, b, c in rows]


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
        lines.append(f"    {registry.ref_of(spec):<34} {spec.dist} {spec.version}  ({hooks})")
        lines += param_lines(spec)
    lines.append("World kinds ([world] kind = NAME):")
    for kind, found in sorted(worlds.items()):
        for w in found:
            if w.problem is None and len(found) == 1:
                lines.append(f"    {kind} ({w.dist} {w.version}): {_change_kinds(w.cls)}")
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
