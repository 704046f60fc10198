"""Packing a partial folder whose runs are all complete into the history file."""

from __future__ import annotations

import os
from pathlib import Path

from ..history.assemble import pack
from ..history.atomic import fsync_path, write_json
from .partial import PACKED, STAMP, stamp_of
from .prepare import remove
from .signals import deferred, pause_at


def finish(partial: Path, out: Path, made: dict | None = None) -> None:
    """Pack a partial folder whose runs are all complete into ``out``, then
    remove it.  The packed file is made inside the folder, stamped, renamed to
    ``out``, and the folder is then removed (:func:`remove`): a stop or a kill
    at any moment leaves the partial folder (``--resume`` packs it again), or
    ``out`` beside the folder it was packed from (``--resume`` knows it by the
    stamp, and removes the folder), or ``out`` alone.  A signal while packing
    removes the packed file and is raised; one after ``out`` is in place is held
    until the folder is gone (``made["finished"]`` is then True)."""
    packed = partial / PACKED
    try:
        pack(partial, packed)
        write_json(partial / STAMP, stamp_of(packed))
        pause_at("packing")
    except BaseException:
        packed.unlink(missing_ok=True)
        raise
    with deferred():
        os.replace(packed, out)
        fsync_path(out.parent)
        if made is not None:
            made["finished"] = True
        pause_at("finishing")
        remove(partial)
