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


class TrialReport(NamedTuple):
    """Where a tuning trial's run reports its intermediate values (``ncs-des tune``'s
    median pruner, :mod:`ncs_des.plugins.pruning`): the study's ``storage``
    (``sqlite:///PATH`` or ``journal:PATH``), its ``study`` name, the Optuna
    ``trial`` number; every ``every`` trials the mean of the record's
    ``series`` over them is reported at step ``offset + trials done``
    (``offset``: the replicate times the run's trials); the pruner's
    ``startup_trials`` and ``warmup_steps``."""

    storage: str
    study: str
    trial: int
    every: int
    series: str
    offset: int = 0
    startup_trials: int = 5
    warmup_steps: int = 0

    def as_list(self) -> list:
        """As JSON (a worker's spec)."""
        return list(self)

    @classmethod
    def from_list(cls, value) -> TrialReport:
        """From :meth:`as_list`'s JSON, each field checked (a ``ValueError`` otherwise)."""
        kinds = (str, str, int, int, str, int, int, int)
        if not (isinstance(value, list) and len(value) == len(kinds)
                and all(isinstance(v, k) and not (k is int and isinstance(v, bool))
                        for v, k in zip(value, kinds, strict=True))):
            raise ValueError(f"spec report: expected [str, str, int, int, str, int, int, int], got {value!r}")
        return cls(*value)
