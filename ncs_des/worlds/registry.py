"""World kinds: the built-ins and those of installed packages.

A package adds a world kind through the ``ncs_des.worlds`` entry-point group:
the entry point's name is the kind and its object a
:class:`~ncs_des.worlds.base.World` subclass whose ``kind`` is that name.  Its
``Config`` model validates the scenario's ``[world]`` table and its
``changes`` the ``[[changes]]`` entries.  A kind that two sources provide, or
an entry point that fails to load, is reported when a scenario selects it.
"""

from __future__ import annotations

import functools
import importlib.metadata
from dataclasses import dataclass

from .base import World

ENTRY_POINT_GROUP = "ncs_des.worlds"


@dataclass(frozen=True)
class WorldKind:
    """One discovered world kind: its class (None if it failed to load), the
    distribution that provides it, and why it cannot be used (or None)."""

    kind: str
    cls: type | None
    dist: str
    version: str
    problem: str | None = None


def _builtins() -> list:
    from .arena import PhototaxisWorld
    from .grid import GridWorld

    return [GridWorld, PhototaxisWorld]


@functools.cache
def _own_version() -> str:
    try:
        return importlib.metadata.version("ncs-des")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def _entry_point_kind(ep) -> WorldKind:
    dist = ep.dist.name if ep.dist is not None else "unknown"
    version = ep.dist.version if ep.dist is not None else "unknown"
    try:
        cls = ep.load()
    except Exception as exc:  # noqa: BLE001 - report it, do not crash every run
        return WorldKind(ep.name, None, dist, version, f"failed to import {ep.value}: {type(exc).__name__}: {exc}")
    if not (isinstance(cls, type) and issubclass(cls, World)):
        return WorldKind(ep.name, None, dist, version, f"{ep.value} is not a subclass of ncs_des.worlds.World")
    if getattr(cls, "kind", None) != ep.name:
        return WorldKind(ep.name, None, dist, version, f"{ep.value}.kind is {getattr(cls, 'kind', None)!r}, not {ep.name!r}")
    return WorldKind(ep.name, cls, dist, version)


def world_kinds(entry_points: bool = True) -> dict[str, list[WorldKind]]:
    """``{kind: [WorldKind, ...]}``: more than one entry is a collision."""
    found: dict[str, list[WorldKind]] = {}
    version = _own_version()
    for cls in _builtins():
        found.setdefault(cls.kind, []).append(WorldKind(cls.kind, cls, "ncs-des", version))
    if entry_points:
        for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
            found.setdefault(ep.name, []).append(_entry_point_kind(ep))
    return found


def world_class(kind: str) -> type[World]:
    """The class of world ``kind``; ``LookupError`` says why there is none."""
    candidates = world_kinds().get(kind)
    if not candidates:
        raise LookupError(f"unknown world kind {kind!r} (known: {', '.join(sorted(world_kinds()))})")
    if len(candidates) > 1:
        sources = " and ".join(f"{c.dist} {c.version}" for c in candidates)
        raise LookupError(f"world kind {kind!r} is provided by {sources}; uninstall or rename one")
    (only,) = candidates
    if only.problem:
        raise LookupError(f"world kind {kind!r} (package {only.dist}): {only.problem}")
    return only.cls


def make_world(cfg, base_dir, rng=None) -> World:
    """The world of a validated ``[world]`` table."""
    return world_class(cfg.kind).from_config(cfg, base_dir, rng)
