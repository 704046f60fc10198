"""Run metadata: which code, on which machine, when and by which command a history was written.

The root attribute ``metadata`` of a history is a JSON object with the keys
of :data:`KEYS` (and ``host`` where ``record.host = true``):

* ``version``: ncs-des's version; ``python``, ``numpy``, ``h5py``, ``pymunk``: theirs;
* ``git_commit``, ``git_dirty``: the commit of the git checkout ncs-des ran from
  and whether its tracked files differed from it (untracked files do not
  count, as with ``git describe --dirty``); both null when ncs-des is not run
  from a checkout, or git is missing or does not answer within
  :data:`GIT_TIMEOUT` seconds (a run never fails for git); taken once per
  process (:func:`checkout_state`): the code a process runs is the code it
  imported, so a later edit of the checkout does not change what it runs, and
  every history it prepares records the checkout as it was when the first one
  was prepared (sparing the four git commands, ~10-25 ms, of each one after);
* ``cpus``: ``os.cpu_count()`` of the machine that prepared the history;
* ``started``, ``finished``: UTC times in ISO 8601; ``started`` is the first
  run's start and ``finished`` the last run's end (null until every planned
  run is complete); each run's own are its group's ``started`` and
  ``finished`` attributes;
* ``command``: the command line (``sys.argv``) that prepared the history.

:func:`collect` takes it when the partial folder is made (``finished`` null),
:func:`completed` fills in the times from the runs when the history is
assembled, and :func:`parse` reads it back, checking each field.
"""

from __future__ import annotations

import functools
import json
import os
import platform
import socket
import subprocess
import sys
from datetime import UTC, datetime
from importlib import metadata as importlib_metadata
from pathlib import Path

from ..errors import HistoryError
from .atomic import json_object

#: the root attribute that holds it
ATTRIBUTE = "metadata"
#: every history's keys, with the type each value has (None aside); ``host`` only where recorded
KEYS: dict[str, type | tuple[type, ...]] = {
    "version": str, "git_commit": str, "git_dirty": bool, "python": str, "numpy": str, "h5py": str,
    "pymunk": str, "cpus": int, "started": str, "finished": str, "command": list,
}  # fmt: skip
HOST = "host"
#: seconds each git command may take before the commit is recorded as unknown
GIT_TIMEOUT = 5.0
#: ncs-des's own source folder: the checkout is the folder above it
PACKAGE_DIR = Path(__file__).resolve().parent.parent


def utc_now() -> str:
    """The time now, UTC, ISO 8601 to the millisecond (``2026-12-21T22:07:16.123+00:00``)."""
    return datetime.now(UTC).isoformat(timespec="milliseconds")


def _git(checkout: Path, *args: str) -> str | None:
    """``git -C checkout ARGS``'s output, stripped; None if git is missing, fails or takes too long."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("GIT_")}  # not another repository's
    try:
        done = subprocess.run(["git", "-C", str(checkout), *args], capture_output=True, text=True,
                              timeout=GIT_TIMEOUT, env=env, stdin=subprocess.DEVNULL, check=False)
    except (OSError, subprocess.SubprocessError, ValueError):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def git_state(package_dir: Path = PACKAGE_DIR) -> tuple[str | None, bool | None]:
    """``(commit, dirty)`` of the git checkout whose top folder holds ``package_dir``
    (ncs-des's source) as a tracked folder; ``(None, None)`` when there is none
    (an installed copy, a checkout of something else around it) or git cannot tell."""
    checkout = Path(package_dir).resolve().parent
    top = _git(checkout, "rev-parse", "--show-toplevel")
    if top is None or Path(top).resolve() != checkout:
        return None, None
    if not _git(checkout, "ls-files", "--", f"{Path(package_dir).name}/__init__.py"):
        return None, None
    commit = _git(checkout, "rev-parse", "HEAD")
    if commit is None:
        return None, None
    status = _git(checkout, "status", "--porcelain", "--untracked-files=no")
    return commit, (None if status is None else bool(status))


@functools.cache
def checkout_state() -> tuple[str | None, bool | None]:
    """:func:`git_state` of ncs-des's own source (:data:`PACKAGE_DIR`), taken at
    the first call in this process and the same at every later one (the module
    docstring says why); ``checkout_state.cache_clear()`` drops it, so that
    the next call asks git again.  :func:`git_state` itself is never cached."""
    return git_state()


def _version(package: str) -> str | None:
    try:
        return importlib_metadata.version(package)
    except importlib_metadata.PackageNotFoundError:
        return None


def collect(host: bool = False) -> dict:
    """The metadata as a run prepares its history: ``started`` now, ``finished`` null;
    ``host`` (the machine's name) only if ``host``; the commit and dirty flag
    are this process's :func:`checkout_state`."""
    commit, dirty = checkout_state()
    out = {
        "version": _version("ncs-des"), "git_commit": commit, "git_dirty": dirty,
        "python": platform.python_version(), "numpy": _version("numpy"), "h5py": _version("h5py"),
        "pymunk": _version("pymunk"), "cpus": os.cpu_count(), "started": utc_now(), "finished": None,
        "command": [str(a) for a in sys.argv],
    }  # fmt: skip
    if host:
        out[HOST] = socket.gethostname()
    return out


def completed(meta: dict, runs: list[dict], planned: int) -> dict:
    """``meta`` with ``started`` the earliest of the runs' ``started`` (else as it was) and
    ``finished`` the latest of their ``finished`` once ``planned`` runs are all complete (else null).
    ``runs``: each run's attributes."""
    starts = [r["started"] for r in runs if isinstance(r.get("started"), str)]
    ends = [r["finished"] for r in runs if isinstance(r.get("finished"), str) and r.get("complete")]
    out = dict(meta)
    if starts:
        out["started"] = min(starts)
    out["finished"] = max(ends) if len(runs) >= planned and len(ends) == len(runs) and ends else None
    return out


def _when(value: str, where: str, key: str) -> None:
    try:
        parsed = datetime.fromisoformat(value)
    except ValueError:
        parsed = None
    if parsed is None or parsed.utcoffset() is None:
        raise HistoryError(f"{where}: {key} is {json.dumps(value)[:40]}, expected a UTC time in ISO 8601")


def parse(text: str, where: str) -> dict:
    """The ``metadata`` attribute's text as a dict of :data:`KEYS` (and ``host`` if recorded),
    each value checked: text, a whole number, true/false, a list of text or null as its key
    wants; a bad one is a one-line :class:`HistoryError` naming ``where`` and the key."""
    value = json_object(text, where)
    wanted = dict(KEYS, **({HOST: str} if HOST in value else {}))
    out = {}
    for key, kind in wanted.items():
        item = value.get(key)
        ok = item is None or (isinstance(item, kind) and not (kind is int and isinstance(item, bool)))
        if ok and kind is list and item is not None:
            ok = all(isinstance(a, str) for a in item)
        if not ok:
            raise HistoryError(f"{where}: {key} is {json.dumps(item)[:40]}, expected "
                               f"{'a list of text' if kind is list else kind.__name__} or null")  # type: ignore[union-attr]
        if kind is str and key in ("started", "finished") and item is not None:
            _when(item, where, key)
        out[key] = item
    return out


def empty() -> dict:
    """The metadata of a history written before it was recorded: every key null."""
    return dict.fromkeys(KEYS)


def one_line(meta: dict) -> str:
    """The metadata on one line, for ``ncs-des summary``."""
    commit = meta.get("git_commit")
    code = f"ncs-des {meta.get('version') or '?'}"
    if commit:
        code += f" (git {commit[:12]}{', dirty' if meta.get('git_dirty') else ''})"
    parts = [code, f"Python {meta.get('python') or '?'}", f"numpy {meta.get('numpy') or '?'}",
             f"h5py {meta.get('h5py') or '?'}", f"pymunk {meta.get('pymunk') or '?'}",
             f"{meta.get('cpus') or '?'} CPUs"]
    if meta.get(HOST):
        parts.append(f"host {meta[HOST]}")
    parts.append(f"{meta.get('started') or '?'} .. {meta.get('finished') or '?'}")
    command = meta.get("command")
    if command:
        parts.append("command: " + " ".join(command))
    return "metadata: " + "; ".join(parts)


__all__ = ["ATTRIBUTE", "GIT_TIMEOUT", "HOST", "KEYS", "checkout_state", "collect", "completed", "empty", "git_state",
           "one_line", "parse", "utc_now"]
