"""Which partial folders ncs-des may continue or delete: only its own.

A partial folder (``OUT.h5.partial/``, :mod:`ncs_des.history.schema`) is
made with the marker file :data:`MARKER` in it, before it appears under its
name.  ``--force`` deletes, and ``--resume`` continues, only a folder that
:func:`check_ours` accepts:

- a folder, not a symbolic link (nor a file, a pipe, ...);
- holding the marker, or (a partial of this format written before the marker
  existed, or one half deleted) nothing but ncs-des's own layout: the root
  file, ``runs/<i>/`` folders of run files, the marker, the packing's files and
  the temporary files of an interrupted write;
- holding no input of the run (the scenario, its map).

Anything else is refused in one line, and nothing is deleted.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from ..errors import OutputError
from ..history.atomic import TMP_SUFFIX, read_json, write_json
from ..history.schema import CHECKPOINT_FILE, END_FILE, ROOT_FILE, RUN_FILE
from ..version import __version__

#: the marker file ncs-des writes into every partial folder it makes
MARKER = "ncs-des-partial.json"
#: the packed history, before it is renamed to OUT.h5
PACKED = "packed.h5"
#: which file PACKED became (device, inode, size, mtime): ``--resume`` knows OUT.h5 is this folder's packing
STAMP = "packed.json"

_TOP = {ROOT_FILE, "runs", MARKER, PACKED, STAMP}
_RUN_FILES = re.compile(rf"^({re.escape(RUN_FILE)}|{re.escape(END_FILE)}|{re.escape(CHECKPOINT_FILE)}"
                        r"|seg-\d+\.npz|snap-\d+\.npz)$")
_TMP = re.compile(rf"^\..+{re.escape(TMP_SUFFIX)}$")


def mark(folder: Path) -> None:
    """Write the marker into a partial folder being made."""
    write_json(Path(folder) / MARKER, {"written_by": "ncs-des", "version": __version__, "pid": os.getpid()})


def made_here(partial: Path) -> bool:
    """Whether this process made ``partial`` (its marker names this pid)."""
    try:
        return read_json(Path(partial) / MARKER).get("pid") == os.getpid()
    except (OSError, ValueError, AttributeError):
        return False


def _stray(partial: Path) -> str | None:
    """The first entry of ``partial`` that is not of ncs-des's layout, or None."""
    for entry in sorted(os.scandir(partial), key=lambda e: e.name):
        if entry.name in _TOP or _TMP.match(entry.name):
            if entry.name == "runs" and not entry.is_dir(follow_symlinks=False):
                return entry.name
            continue
        return entry.name
    runs = partial / "runs"
    if not runs.is_dir():
        return None
    for run in sorted(os.scandir(runs), key=lambda e: e.name):
        if not run.is_dir(follow_symlinks=False) or not (run.name.isdigit() or _TMP.match(run.name)):
            return f"runs/{run.name}"
        for entry in os.scandir(run.path):
            if not entry.is_file(follow_symlinks=False) or not (_RUN_FILES.match(entry.name) or _TMP.match(entry.name)):
                return f"runs/{run.name}/{entry.name}"
    return None


def _inside(path: Path, folder: Path) -> bool:
    try:
        Path(os.path.realpath(path)).relative_to(os.path.realpath(folder))
    except ValueError:
        return False
    return True


def check_ours(partial: Path, inputs=(), verb: str = "discard") -> None:
    """Refuse a ``partial`` (that exists) which ncs-des did not write, or which
    holds one of ``inputs``: one line naming what it is; ``verb`` says what was asked."""
    partial = Path(partial)
    mine = f"{partial}: is not a partial history ncs-des wrote"
    advice = "remove it yourself or choose another -o"
    if partial.is_symlink():
        raise OutputError(f"{mine} but a symbolic link; ncs-des does not {verb} what it points to; {advice}")
    if not partial.is_dir():
        raise OutputError(f"{mine} (it is not a folder); {advice}")
    for source in inputs:
        if _inside(source, partial):
            raise OutputError(f"{partial}: holds {source}, an input of this run; ncs-des does not {verb} it; {advice}")
    if (partial / MARKER).is_file():
        return
    stray = _stray(partial)
    if stray is not None:
        raise OutputError(f"{mine} (no {MARKER}, and it holds {stray}); {advice}")


def stamp_of(path: Path) -> dict:
    st = os.stat(path)
    return {"device": st.st_dev, "inode": st.st_ino, "size": st.st_size, "mtime_ns": st.st_mtime_ns}
