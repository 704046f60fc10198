"""Reading the text files a scenario names (the scenario itself, a map): safely.

Only regular files are read (not ``/dev/zero``, a pipe or a folder), up to a
size limit, as UTF-8.  Every refusal is a :class:`~ncs_des.errors.ScenarioError`
naming the file and what was expected, and never echoes the file's content.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from .errors import ScenarioError

#: the largest scenario or map file read, in bytes
MAX_TEXT_BYTES = 1 << 20


def read_text(path, what: str, limit: int = MAX_TEXT_BYTES) -> str:
    """The UTF-8 text of regular file ``path``; ``what`` names it in errors
    (``"scenario"``, ``"map"``)."""
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))  # a FIFO must not block the open
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read {what}: {exc.strerror or exc}") from None
    info = os.fstat(fd)
    if not stat.S_ISREG(info.st_mode):
        os.close(fd)
        raise ScenarioError(f"{path}: cannot read {what}: not a regular file")
    with os.fdopen(fd, "rb") as f:
        if info.st_size > limit:
            raise ScenarioError(f"{path}: cannot read {what}: {info.st_size:,} bytes, more than the "
                                f"{limit:,} a {what} may have")
        try:
            data = f.read(limit + 1)
        except OSError as exc:
            raise ScenarioError(f"{path}: cannot read {what}: {exc.strerror or exc}") from None
    if len(data) > limit:
        raise ScenarioError(f"{path}: cannot read {what}: more than the {limit:,} bytes a {what} may have")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: cannot read {what}: not UTF-8 text (byte {exc.start + 1:,} is not)") from None
