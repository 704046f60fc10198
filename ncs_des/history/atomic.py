"""Files that appear whole or not at all.

A file is written under a temporary name in its final folder, synced to
disk, and renamed into place (``os.replace`` is atomic on POSIX), then the
folder is synced so that the new name survives a power cut too.  A process
killed at any moment leaves either the old file, or the new one, and at most
a ``*.tmp`` file that readers ignore.
"""

from __future__ import annotations

import json
import os
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import HistoryError

TMP_SUFFIX = ".tmp"


def fsync_path(path: Path) -> None:
    """Sync a file, or a folder's entries, to disk."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextmanager
def replacing(path: Path):
    """Yield a temporary path beside ``path``; on a clean exit, sync it and
    rename it to ``path``; on an exception, remove it."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}{TMP_SUFFIX}")
    try:
        yield tmp
        fsync_path(tmp)
        os.replace(tmp, path)
        fsync_path(path.parent)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_arrays(path: Path, arrays: dict) -> None:
    """``{name: array}`` as an ``.npz`` file (no pickles), atomically."""
    with replacing(path) as tmp, open(tmp, "wb") as fh:
        named: dict[str, Any] = {k: np.asarray(v) for k, v in arrays.items()}  # (not savez's own keywords)
        np.savez(fh, **named)


def read_arrays(path: Path) -> dict:
    """An ``.npz`` written by :func:`write_arrays`, as ``{name: array}``."""
    with np.load(path, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


def write_json(path: Path, value) -> None:
    with replacing(path) as tmp:
        tmp.write_text(json.dumps(value, sort_keys=True, indent=1), encoding="utf-8")


def read_json(path: Path):
    return json.loads(Path(path).read_text(encoding="utf-8"))


def json_object(text: str, where: str) -> dict:
    """``text`` parsed as a JSON object; else a :class:`HistoryError`:
    ``<where> is not valid JSON (...)`` or ``<where> is JSON but not an object``."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise HistoryError(f"{where} is not valid JSON ({exc})") from None
    if not isinstance(value, dict):
        raise HistoryError(f"{where} is JSON but not an object")
    return value
