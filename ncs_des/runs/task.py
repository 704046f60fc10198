"""One replicate to run, as the runner and a study hand it out (:mod:`.runner`, :mod:`.pool`)."""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

from ..config.loading import Loaded
from ..errors import NcsError, RunFailed, one_line
from ..history.schema import PARTIAL_SUFFIX
from ..plugins.context import StudyPoint, TrialReport


class Task(NamedTuple):
    """One replicate to run: replicate ``index`` of ``loaded`` into the partial
    folder ``partial``; ``point``: the study point it belongs to (its observers' context);
    ``tuning``: where it reports, as a run of a tuning trial (:mod:`ncs_des.plugins.pruning`)."""

    loaded: Loaded
    partial: Path
    index: int  # type: ignore[assignment]  # (a field shadowing tuple.index; its name is kept)
    point: StudyPoint | None = None
    tuning: TrialReport | None = None

    def where(self, history: bool = True) -> str:
        """How its errors begin: ``run I``, after its history's name with ``history``."""
        where = f"run {self.index}"
        return f"{self.partial.name.removesuffix(PARTIAL_SUFFIX)} {where}" if history else where

    def raised(self, error: BaseException) -> bool:
        """Whether ``error`` is one :meth:`failed` made of this task's (with its history)."""
        return str(error).startswith(f"{self.where()}: ")

    def failed(self, exc: BaseException, history: bool = True) -> Exception:
        """``exc``, raised by this task, as an error whose message begins with
        the run it came from, and its history (a study's tasks write many)."""
        where = self.where(history)
        if isinstance(exc, NcsError):
            return NcsError(f"{where}: {exc}")
        return RunFailed(f"{where}: {one_line(exc)}")
