"""One writer per output: a lock on ``OUT.h5.lock`` for the whole life of a run.

The lock is ``fcntl.flock`` on the lock file, which names the holder's pid.
The kernel releases it when the holder dies, however it dies, so a lock file
left by a killed run is *stale*: the next run takes it over (and says so).
A second run on a path whose lock is held is refused with the holder's pid.
Local file systems only: ``flock`` is not reliable over NFS.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from pathlib import Path
from typing import cast

from ..errors import OutputError


def lock_path(out) -> Path:
    out = Path(out)
    return out.with_name(out.name + ".lock")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def held_by(out) -> str | None:
    """The pid holding ``out``'s lock now, or None (a probe: it takes nothing)."""
    try:
        fd = os.open(lock_path(out), os.O_RDONLY)
    except OSError:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return os.pread(fd, 64, 0).decode(errors="replace").strip() or "unknown"
    else:
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)


def refuse_if_held(out) -> None:
    holder = held_by(out)
    if holder is not None:
        raise OutputError(
            f"{Path(out)}: another ncs-des run (pid {holder}) is writing this history; "
            f"wait for it to finish, or choose another -o"
        )


class OutputLock:
    """``with OutputLock(out):`` holds the lock of history ``out``; ``stale``
    is the pid whose abandoned lock was taken over, if any."""

    def __init__(self, out):
        self.out = Path(out)
        self.path = lock_path(out)
        self.fd = None
        self.stale = None

    def __enter__(self) -> OutputLock:
        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                raise OutputError(f"{self.out}: cannot create the lock file "
                                  f"{self.path.name}: {exc.strerror or exc}") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                refuse_if_held(self.out)
                continue  # released meanwhile: try again
            try:  # the holder before us may have removed the file after we opened it
                same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        previous = os.pread(fd, 64, 0).decode(errors="replace").strip()
        if previous.isdigit() and int(previous) != os.getpid() and not _alive(int(previous)):
            self.stale = int(previous)
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self.fd = fd
        return self

    def __exit__(self, *exc) -> None:
        with contextlib.suppress(FileNotFoundError):
            self.path.unlink()  # while still held: a waiting run then sees a fresh file
        os.close(cast(int, self.fd))  # (held: opened by __enter__)
        self.fd = None
