"""SIGINT and SIGTERM while a scenario runs: the first stops gracefully, the second at once.

The first signal asks every run in flight to stop at its next trial boundary,
after writing its rows and a checkpoint; queued runs are not started.  The
second stops at once (the files written so far stay readable).  The exit
status is 128 + the first signal's number: 130 for SIGINT, 143 for SIGTERM.
"""

from __future__ import annotations

import signal

from ..errors import NcsError

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Aborted(BaseException):
    """The second signal: unwind at once (not an ``Exception``, so nothing on the way swallows it)."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


class Interrupted(NcsError):
    """A run stopped by a signal: the message says what was kept; ``status`` is the exit status."""

    def __init__(self, message: str, signum: int):
        super().__init__(message)
        self.signum = signum
        self.status = 128 + signum


def name(signum: int) -> str:
    return signal.Signals(signum).name


class Stopper:
    """``with Stopper(on_first, on_second) as stopper:`` catches SIGINT and
    SIGTERM inside the block.  ``stopper.signum`` is the first one caught (or
    None); ``on_first()`` runs when it comes, and the second raises
    :class:`Aborted` after ``on_second()``."""

    def __init__(self, on_first=None, on_second=None):
        self.signum = None
        self.on_first = on_first
        self.on_second = on_second
        self._previous = {}

    def requested(self) -> bool:
        return self.signum is not None

    def _handle(self, signum, frame) -> None:
        if self.signum is None:
            self.signum = signum
            if self.on_first is not None:
                self.on_first()
            return
        if self.on_second is not None:
            self.on_second()
        raise Aborted(self.signum)

    def __enter__(self) -> "Stopper":
        for sig in SIGNALS:
            self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
