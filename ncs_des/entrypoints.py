"""Installed distributions: this package's version, and the entry points other
packages declare (plugins, world kinds), each loaded with where it came from."""

from __future__ import annotations

import functools
import importlib.metadata
from typing import NamedTuple

OWN_DIST = "ncs-des"
#: the entry-point group of world kinds (``ncs_des.worlds.registry``)
WORLD_GROUP = "ncs_des.worlds"


@functools.cache
def own_version() -> str:
    """The installed version of ncs-des ("unknown" when running from a bare source tree)."""
    try:
        return importlib.metadata.version(OWN_DIST)
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


class Loaded(NamedTuple):
    """One entry point: its name, distribution and version, and the object it
    names, or None and why it failed to import."""

    name: str
    dist: str
    version: str
    obj: object
    problem: str | None


def entry_points(group: str) -> list[Loaded]:
    """Every entry point of ``group``, loaded; an import that fails is reported, not raised."""
    found = []
    for ep in importlib.metadata.entry_points(group=group):
        dist = ep.dist.name if ep.dist is not None else "unknown"
        version = ep.dist.version if ep.dist is not None else "unknown"
        try:
            found.append(Loaded(ep.name, dist, version, ep.load(), None))
        except Exception as exc:  # noqa: BLE001 - third-party code: report it, do not crash every run
            found.append(Loaded(ep.name, dist, version, None,
                                f"failed to import {ep.value}: {type(exc).__name__}: {exc}"))
    return found
