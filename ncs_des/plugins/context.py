"""A run's context, as its observers get it (``ncs_run_start(..., context)``).

:class:`RunContext` says where and what a run is: the history it writes, its
partial folder, its replicate, and in a study its point (number, name and
settings).  An observer that writes files of its own names them from it
(:meth:`RunContext.beside`), so that no two runs of a sweep write the same file.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple


class StudyPoint(NamedTuple):
    """The point of a study a run belongs to: its number, its name (a listed
    point's, else its grid values as ``key = value, ...``) and its settings
    (``(key, value as TOML)`` pairs, the point's values)."""

    number: int
    name: str
    settings: tuple[tuple[str, str], ...] = ()


class RunContext(NamedTuple):
    """One run's context.  ``out``: the history file the run writes
    (``OUT.h5``; None for a run that writes none, e.g. a driven agent);
    ``folder``: the partial folder its files go to (``OUT.h5.partial``, or a
    scratch folder for a task on Dask); ``run_index``: the replicate;
    ``point``: its study point, None outside a study."""

    run_index: int
    out: Path | None = None
    folder: Path | None = None
    point: StudyPoint | None = None

    def beside(self, suffix: str) -> Path | None:
        """A path beside the history, its ``.h5`` replaced by ``suffix``
        (``OUT.tb`` for ``".tb"``); None without a history."""
        if self.out is None:
            return None
        return self.out.with_name(self.out.name.removesuffix(".h5") + suffix)

    @property
    def hparams(self) -> dict[str, str]:
        """The point's settings as ``{key: value as TOML}`` (empty outside a study)."""
        return dict(self.point.settings) if self.point is not None else {}
