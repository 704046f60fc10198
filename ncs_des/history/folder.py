"""A partial history folder checked before a reader assembles it.

:func:`check_folder` is what :func:`~.reader.open_history` runs on an
``OUT.h5.partial`` folder before it reads a byte of its data:

* only the history's own regular files are opened: ``root.h5``, and in each
  ``runs/<i>/`` folder ``run.json``, ``end.json``, ``seg-<t>.npz`` and
  ``snap-<t>.npz`` must be regular files (``lstat``: not a symbolic link, a
  FIFO or a device), ``runs`` and ``runs/<i>`` real folders, so a reader
  never blocks on a FIFO nor reads ``/dev/zero`` or a file outside the folder;
  other names (the checkpoint, ``*.tmp`` files) are never opened by a reader;
* a run's segments follow on from each other from trial 0: each holds
  ``_segment = [first, next, steps]`` with ``first`` its name's trial, the
  previous segment's ``next`` (no segment missing, none overlapping),
  ``next > first`` and steps that do not decrease;
* each segment belongs to its run: its ``_origin`` (the writer's
  :func:`~.writer.run_origin`, the run's index and seed) is that of the
  folder's ``run.json`` (segments written before ``_origin`` existed have
  none: such segments may only come first, as in a run begun by an older
  ncs-des and resumed by this one).

Every failure is one :class:`~ncs_des.errors.HistoryError` line naming the
folder and the file.  Only ``_segment`` and ``_origin`` are read from each
segment (its other arrays are read once, by the assembler).
"""

from __future__ import annotations

import json
import os
import stat
import zipfile
from pathlib import Path

import numpy as np

from ..errors import HistoryError
from .schema import END_FILE, ROOT_FILE, RUN_FILE, where_in
from .segments import ORIGIN, SEGMENT, SNAPSHOT, run_origin, segment_files

_TYPES = ((stat.S_ISLNK, "a symbolic link"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a device"),
          (stat.S_ISBLK, "a device"), (stat.S_ISSOCK, "a socket"), (stat.S_ISDIR, "a folder"))  # fmt: skip


def _kind(mode: int) -> str:
    return next((text for test, text in _TYPES if test(mode)), "not a regular file")


def _lstat(partial: Path, path: Path) -> os.stat_result | None:
    try:
        return os.lstat(path)
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise HistoryError(f"{where_in(partial, path)} cannot be read ({exc.strerror})") from None


def _regular(partial: Path, path: Path) -> bool:
    """Whether ``path`` is there; a :class:`HistoryError` if it is there but not a regular file."""
    st = _lstat(partial, path)
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise HistoryError(f"{where_in(partial, path)} is {_kind(st.st_mode)}, expected a regular file of the history "
                           f"(a reader opens only the history's own files)")  # fmt: skip
    return st is not None


def _folder(partial: Path, path: Path) -> bool:
    """Whether ``path`` is there; a :class:`HistoryError` if it is there but not a real folder."""
    st = _lstat(partial, path)
    if st is not None and not stat.S_ISDIR(st.st_mode):
        kind = ("a symbolic link" if stat.S_ISLNK(st.st_mode)
                else "a file" if stat.S_ISREG(st.st_mode) else _kind(st.st_mode))
        raise HistoryError(f"{where_in(partial, path)} is {kind}, expected a folder of the history")
    return st is not None


def _entries(partial: Path, folder: Path) -> list[str]:
    try:
        return sorted(os.listdir(folder))
    except OSError as exc:
        raise HistoryError(f"{where_in(partial, folder)} cannot be listed ({exc.strerror})") from None


def _head(partial: Path, path: Path) -> tuple[np.ndarray | None, str | None]:
    """``_segment`` and ``_origin`` of a segment (None where absent)."""
    where = where_in(partial, path)
    try:
        if not zipfile.is_zipfile(path):
            raise HistoryError(f"{where} is not an .npz file (it is damaged)")
        with np.load(path, allow_pickle=False) as data:
            segment = data["_segment"] if "_segment" in data.files else None
            origin = data[ORIGIN] if ORIGIN in data.files else None
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as exc:
        raise HistoryError(f"{where} cannot be read, it is damaged ({' '.join(str(exc).split())[:200]})") from None
    if origin is not None and (origin.shape != () or origin.dtype.kind != "U"):
        raise HistoryError(f"{where}: its {ORIGIN} is not one text (the file is damaged)")
    return segment, None if origin is None else str(origin)


def _identity(partial: Path, folder: Path) -> str | None:
    """The run's identity from its ``run.json`` (None if it has none, or it cannot tell)."""
    try:
        attrs = json.loads((folder / RUN_FILE).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None  # the assembler reports a run.json it cannot read
    return run_origin(attrs) if isinstance(attrs, dict) else None


def _shown(origin: str) -> str:
    try:
        return f"run {json.loads(origin).get('run_index')}"
    except (json.JSONDecodeError, AttributeError):
        return "another run"


def check_segments(partial: Path, folder: Path) -> None:
    """A run's segments follow on from trial 0 and belong to the run (see the module's docstring)."""
    identity = _identity(partial, folder) if (folder / RUN_FILE).is_file() else None
    expected = steps = 0
    origins: set[str] = set()  # the origins seen so far
    for first, path in segment_files(folder):
        where = where_in(partial, path)
        segment, origin = _head(partial, path)
        if segment is None or segment.shape != (3,) or segment.dtype.kind not in "iu":
            raise HistoryError(f"{where} has no _segment = [first, next, steps]")
        if origin is None and origins:
            raise HistoryError(f"{where} does not say which run it belongs to, but the segments before it do "
                               f"(a segment was copied in)")  # fmt: skip
        if origin is not None:
            origins.add(origin)
        if origin is not None and identity is not None and origin != identity:
            raise HistoryError(f"{where} belongs to {_shown(origin)}, not to this run ({_shown(identity)}): "
                               f"a segment was copied from another run")  # fmt: skip
        start, end, total = (int(v) for v in segment)
        if start != first:
            raise HistoryError(f"{where} holds trials from {start}, but its name says from "
                               f"{first} (the folder is damaged)")
        if start > expected:
            raise HistoryError(f"{where} begins at trial {start}, but the segments before it end at trial {expected}: "
                               f"trials {expected}..{start - 1} are missing (a segment is missing)")  # fmt: skip
        if start < expected:
            raise HistoryError(f"{where} begins at trial {start}, inside the trials 0..{expected - 1} of the segments "
                               f"before it (segments overlap)")  # fmt: skip
        if end <= start or total < steps:
            raise HistoryError(f"{where}: _segment is {segment.tolist()}, expected [first, next > first, steps "
                               f"at least the {steps} before it]")  # fmt: skip
        expected, steps = end, total


def check_folder(partial) -> None:
    """Check a partial history folder before it is read (see the module's docstring)."""
    partial = Path(partial)
    _regular(partial, partial / ROOT_FILE)
    runs = partial / "runs"
    if not _folder(partial, runs):
        return
    for name in _entries(partial, runs):
        folder = runs / name
        if not name.isdigit() or not _folder(partial, folder):
            continue
        for entry in _entries(partial, folder):
            if entry in (RUN_FILE, END_FILE) or SEGMENT.match(entry) or SNAPSHOT.match(entry):
                _regular(partial, folder / entry)
        check_segments(partial, folder)


__all__ = ["check_folder", "check_segments"]
