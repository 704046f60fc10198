"""SIGINT and SIGTERM while a scenario runs: the first stops gracefully, the second at once.

The first signal asks every run in flight to stop at its next trial boundary,
after writing its rows and a checkpoint; queued runs are not started.  The
second stops at once (the files written so far stay readable).  The exit
status is 128 + the first signal's number: 130 for SIGINT, 143 for SIGTERM.

Outside the trial loop there is nothing to checkpoint: during start-up
(loading, the partial folder being made) and packing, :func:`at_once` turns
the first signal into :class:`Aborted` at once, and what was half written is
removed on the way out; while a finished history is put in place and its
partial folder removed, :func:`deferred` holds the signal until that is done.

Test-only: ``NCS_DES_TEST_PAUSE_AT=MOMENT:FILE`` makes the process, at the
named moment (:func:`pause_at`), write its pid to ``FILE`` and wait there until
``FILE`` is removed (it then goes on) or a signal comes (which acts as it would
at that moment).  Tests use it to stop a run at a moment of their choosing by
waiting on the file, not on time.  Nothing else sets or reads it.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from contextlib import contextmanager
from pathlib import Path

from ..errors import NcsError

SIGNALS = (signal.SIGINT, signal.SIGTERM)
#: test-only (see the module docstring)
PAUSE_ENV = "NCS_DES_TEST_PAUSE_AT"
_received = [0]  # signals this module's handlers have seen: ends a pause_at


class Aborted(BaseException):
    """The second signal: unwind at once (not an ``Exception``, so nothing on the way swallows it)."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


class Interrupted(NcsError):
    """A run stopped by a signal: the message says what was kept; ``status`` is the exit status.
    ``then`` is what continues it: ``"resume"`` (the partial history it kept),
    ``"again"`` (nothing was written: the same command) or ``"nothing"`` (it had finished)."""

    def __init__(self, message: str, signum: int, then: str = "resume"):
        super().__init__(message)
        self.signum = signum
        self.status = 128 + signum
        self.then = then


def name(signum: int) -> str:
    return signal.Signals(signum).name


def _install(handler) -> dict:
    if threading.current_thread() is not threading.main_thread():  # signals go to the main thread only
        return {}
    return {sig: signal.signal(sig, handler) for sig in SIGNALS}


def _restore(previous: dict) -> None:
    for sig, handler in previous.items():
        signal.signal(sig, handler)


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
        _received[0] += 1
        if self.signum is None:
            self.signum = signum
            if self.on_first is not None:
                self.on_first()
            return
        if self.on_second is not None:
            self.on_second()
        raise Aborted(self.signum)

    def __enter__(self) -> Stopper:
        self._previous = _install(self._handle)
        return self

    def __exit__(self, *exc) -> None:
        _restore(self._previous)


@contextmanager
def at_once():
    """In the block, the first SIGINT or SIGTERM raises :class:`Aborted` where
    the code is; later ones (while it unwinds) are noted, not raised, so the
    cleanup on the way out is not cut short.  Outside the block the previous
    handlers are back."""
    state = {"signum": None}

    def handle(signum, frame):
        _received[0] += 1
        if state["signum"] is None:
            state["signum"] = signum
            raise Aborted(signum)

    previous = _install(handle)
    try:
        yield
    finally:
        _restore(previous)


class _Held:
    signum: int | None = None


@contextmanager
def deferred():
    """In the block, SIGINT and SIGTERM are noted; at its end the first one is
    raised as :class:`Aborted` (for steps that must not stop half done)."""
    held = _Held()

    def handle(signum, frame):
        _received[0] += 1
        if held.signum is None:
            held.signum = signum

    previous = _install(handle)
    try:
        yield held
    finally:
        _restore(previous)
    if held.signum is not None:
        raise Aborted(held.signum)


def pause_at(moment: str) -> None:
    """Test-only (``NCS_DES_TEST_PAUSE_AT=MOMENT:FILE``, see the module
    docstring): at ``moment``, write the pid to FILE and wait until FILE is
    removed or a signal comes; otherwise nothing."""
    spec = os.environ.get(PAUSE_ENV)
    if not spec:
        return
    wanted, _, file = spec.partition(":")
    if wanted != moment or not file:
        return
    path, seen = Path(file), _received[0]
    path.write_text(f"{os.getpid()}\n")
    deadline = time.monotonic() + 300  # a test that forgot the process does not leave it forever
    while path.exists() and _received[0] == seen and time.monotonic() < deadline:
        time.sleep(0.01)
