"""World kinds: the built-ins and those of installed packages.

A package adds a world kind through the ``ncs_des.worlds`` entry-point group:
the entry point's name is the kind and its object a
:class:`~ncs_des.kernel.world.World` subclass whose ``kind`` is that name.  Its
``Config`` model validates the scenario's ``[world]`` table and its
``changes`` the ``[[changes]]`` entries.  A kind that two sources provide, or
an entry point that fails to load, is reported when a scenario selects it.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import cast

from ..entrypoints import OWN_DIST, WORLD_GROUP, entry_points, own_version
from ..kernel.world import World

ENTRY_POINT_GROUP = WORLD_GROUP


@dataclass(frozen=True)
class WorldKind:
    """One discovered world kind: its class (None if it failed to load), the
    distribution that provides it, and why it cannot be used (or None)."""

    kind: str
    cls: type[World] | None
    dist: str
    version: str
    problem: str | None = None


#: the built-in kinds: name -> ``"module:attr"``, imported only when a scenario (or a listing) asks for the kind
BUILTIN_KINDS = {
    "grid": "ncs_des.worlds.grid:GridWorld",
    "arena": "ncs_des.worlds.arena:PhototaxisWorld",
    "gymnasium": "ncs_des.worlds.gymenv:GymWorld",
    "robot": "ncs_des.worlds.robot:RobotWorld",
}


def _builtin(kind: str) -> type[World]:
    module, attr = BUILTIN_KINDS[kind].split(":")
    return getattr(importlib.import_module(module), attr)


def _check_kind(ep) -> WorldKind:
    cls = ep.obj
    if ep.problem:
        return WorldKind(ep.name, None, ep.dist, ep.version, ep.problem)
    if not (isinstance(cls, type) and issubclass(cls, World)):
        return WorldKind(ep.name, None, ep.dist, ep.version, f"{cls!r} is not a subclass of ncs_des.worlds.World")
    if getattr(cls, "kind", None) != ep.name:
        return WorldKind(ep.name, None, ep.dist, ep.version,
                         f"{cls.__name__}.kind is {getattr(cls, 'kind', None)!r}, not {ep.name!r}")
    return WorldKind(ep.name, cls, ep.dist, ep.version)


def world_kinds(installed: bool = True, kind: str | None = None) -> dict[str, list[WorldKind]]:
    """``{kind: [WorldKind, ...]}``: more than one entry is a collision.  ``kind``: import
    only that built-in kind (the others are left out); every installed entry point is loaded."""
    found: dict[str, list[WorldKind]] = {}
    for name in BUILTIN_KINDS if kind is None else [k for k in BUILTIN_KINDS if k == kind]:
        found.setdefault(name, []).append(WorldKind(name, _builtin(name), OWN_DIST, own_version()))
    if installed:
        for ep in entry_points(ENTRY_POINT_GROUP):
            found.setdefault(ep.name, []).append(_check_kind(ep))
    return found


def world_class(kind: str) -> type[World]:
    """The class of world ``kind``; ``LookupError`` says why there is none."""
    candidates = world_kinds(kind=kind).get(kind)
    if not candidates:
        raise LookupError(f"unknown world kind {kind!r} (known: {', '.join(sorted(world_kinds()))})")
    if len(candidates) > 1:
        sources = " and ".join(f"{c.dist} {c.version}" for c in candidates)
        raise LookupError(f"world kind {kind!r} is provided by {sources}; uninstall or rename one")
    (only,) = candidates
    if only.problem:
        raise LookupError(f"world kind {kind!r} (package {only.dist}): {only.problem}")
    return cast("type[World]", only.cls)  # (one that failed to load has a problem)


def make_world(cfg, base_dir, rng=None) -> World:
    """The world of a validated ``[world]`` table."""
    return world_class(cfg.kind).from_config(cfg, base_dir, rng)
