"""Installed distributions: this package's version, and the entry points other
packages declare (plugins, world kinds), each loaded with where it came from."""

from __future__ import annotations

import functools
import importlib.metadata
import os
import sys
import time
from typing import Any, NamedTuple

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


#: importlib.metadata's own scan (a stand-in put in its place, as tests do, is called every time)
_SCAN = importlib.metadata.entry_points
#: the last scan of each group: ``group -> (the scan's key, its entry points)``
_scans: dict[str, tuple[tuple, tuple[Any, ...]]] = {}


#: a folder changed this recently (ns) may change again within its clock's tick, unseen: read it again
_SETTLED_NS = 2_000_000_000


def _path_key() -> tuple | None:
    """What the scan of the installed distributions reads: the entries of ``sys.path`` and, of each, which
    file it is and when it last changed (a distribution installed or removed there adds or removes its
    ``.dist-info``); None when one changed in the last two seconds."""
    key: list[tuple] = []
    recent = time.time_ns() - _SETTLED_NS
    for entry in sys.path:
        try:
            st = os.stat(entry or ".")
        except (OSError, TypeError, ValueError):
            key.append((entry, None))
            continue
        if st.st_mtime_ns > recent:
            return None
        key.append((entry, st.st_dev, st.st_ino, st.st_mtime_ns))
    return tuple(key)


def _scan(group: str) -> tuple[Any, ...]:
    """``importlib.metadata.entry_points(group=group)``, read again only when ``sys.path`` or a folder
    on it has changed since the last read (each read opens every installed distribution's metadata:
    tens of milliseconds, once per plugin or world-kind lookup)."""
    if importlib.metadata.entry_points is not _SCAN:
        return tuple(importlib.metadata.entry_points(group=group))
    key = _path_key()
    last = _scans.get(group)
    if key is not None and last is not None and last[0] == key:
        return last[1]
    found = tuple(_SCAN(group=group))
    if key is not None:
        _scans[group] = (key, found)
    return found


def entry_points(group: str) -> list[Loaded]:
    """Every entry point of ``group``, loaded; an import that fails is reported, not raised."""
    found = []
    for ep in _scan(group):
        dist = ep.dist.name if ep.dist is not None else "unknown"
        version = ep.dist.version if ep.dist is not None else "unknown"
        try:
            found.append(Loaded(ep.name, dist, version, ep.load(), None))
        except Exception as exc:  # noqa: BLE001 - third-party code: report it, do not crash every run
            found.append(Loaded(ep.name, dist, version, None,
                                f"failed to import {ep.value}: {type(exc).__name__}: {exc}"))
    return found
