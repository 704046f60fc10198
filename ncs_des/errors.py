"""Errors the command line reports in one line, without a traceback.

Each message names the file, the key and what was expected; the CLI prints
``ncs-des: error: <message>`` and exits with status 2.  Anything else that
escapes (a bug, a plugin's exception, memory running out) is one line too,
with status 1 (:func:`one_line`), unless ``--debug`` or ``NCS_DES_DEBUG=1``
asks for the traceback.
"""

import traceback


class NcsError(Exception):
    """Base of the errors that are the user's to fix (bad input, refused output)."""


class ScenarioError(NcsError):
    """A scenario file, an override or a map is not what the run needs."""


class OutputError(NcsError):
    """The output path exists (and ``--force`` was not given) or is unwritable."""


class HistoryError(NcsError):
    """A history file is missing, unreadable or not an ncs-des history."""


class RunFailed(Exception):
    """A replicate's process failed for a reason that is not the user's to fix
    (its message is already one line, as :func:`one_line` makes it)."""


class ContractBroken(RunFailed):
    """A world's or a plugin's output broke its contract during a run (a NaN
    reward, an observation of the wrong shape, an action out of range...).

    ``what``: what was expected and what came; ``who``: the world or the
    plugin and hook it came from (None until the kernel names the world);
    ``where``: the trial and step (set by the kernel).  Status 1 at the
    command line: the run stops, its partial history is kept."""

    def __init__(self, what: str, who: str | None = None, where: str = ""):
        super().__init__(what, who, where)
        self.what, self.who, self.where = what, who, where

    def __str__(self) -> str:
        return f"{self.who}{self.where}: {self.what}" if self.who else f"{self.what}{self.where}"


def one_line(exc: BaseException) -> str:
    """``Type: message (at file:line)`` of an unexpected exception, on one line;
    the place is the innermost frame of the first cause (SimPy re-raises a
    process's exception as the cause of a copy), where a plugin author would look."""
    if isinstance(exc, RunFailed):
        return str(exc)
    text = " ".join(str(exc).split()) or "(no message)"
    if len(text) > 300:
        text = text[:300] + "..."
    root = exc
    while root.__cause__ is not None:
        root = root.__cause__
    frames = traceback.extract_tb(root.__traceback__)
    where = f" (at {frames[-1].filename}:{frames[-1].lineno})" if frames else ""
    return f"{type(exc).__name__}: {text}{where}"


class LinkLost(NcsError):
    """What a run drives over a link (a robot) was lost or never reached: refused,
    silent, closed.  A run of a world that checkpoints every trial keeps its last
    trial boundary, and ``--resume`` continues it once the robot is back; the CLI
    adds the command that does."""
