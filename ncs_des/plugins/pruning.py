"""The tuner's observer: a tuning trial's intermediate values, and its median pruner's answer.

``ncs-des tune`` (:mod:`ncs_des.studies.tune`) gives each run of a trial a
:class:`~.context.TrialReport`; the run then carries a :class:`PruningObserver`
beside its scenario's observers.  Every ``every`` trials it reports the mean
of one series of the trial records (``time_to_goal``, ``steps``, ...) over
those trials to the study's storage, at step ``offset + trials done``, and
asks Optuna's :class:`~optuna.pruners.MedianPruner` whether the trial should
stop.  If so, the trial is marked pruned in the storage and the run stops at
that trial boundary, at a checkpoint, as a signal would stop it: its partial
history is kept.  The observer only reads the records, so the history is the
one the run writes without it, bit for bit.

:func:`open_storage` opens a study's storage from its text, in the tuner and
in a worker process alike (Optuna is the ``tune`` extra).
"""

from __future__ import annotations

import math
from typing import Any

from ..errors import NcsError
from .context import TrialReport
from .hookspecs import hookimpl

#: the storage text's prefixes: SQLite through Optuna's RDB storage, or its journal file
SQLITE, JOURNAL = "sqlite:///", "journal:"


def require_optuna(what: str) -> None:
    """A one-line :class:`NcsError` when Optuna is not installed: ``what`` needs it."""
    try:
        import optuna  # noqa: F401  # lazy: an optional dependency, the `tune` extra
    except ImportError:
        raise NcsError(f"{what} needs Optuna, which is not installed (pip install 'ncs-des[tune]')") from None


def open_storage(text: str) -> Any:
    """The Optuna storage ``text`` names: ``sqlite:///PATH`` (an RDB storage,
    waiting up to a minute for another process's write) or ``journal:PATH``
    (a journal file, with its own lock file)."""
    import optuna  # lazy: an optional dependency, the `tune` extra

    quiet()
    if text.startswith(JOURNAL):
        from optuna.storages.journal import JournalFileBackend, JournalFileOpenLock  # lazy: as above

        path = text.removeprefix(JOURNAL)
        return optuna.storages.JournalStorage(JournalFileBackend(path, lock_obj=JournalFileOpenLock(path)))
    return optuna.storages.RDBStorage(text, engine_kwargs={"connect_args": {"timeout": 60}})


def quiet() -> None:
    """Optuna's logger at warnings only: no line per trial in a run's output."""
    import optuna  # lazy: as above

    optuna.logging.set_verbosity(optuna.logging.WARNING)


class PruningObserver:
    """Observer of one run of a tuning trial (module docstring).  ``pruned``:
    whether the pruner stopped the trial (the run then stops at its next
    trial boundary: :meth:`stop_requested`)."""

    name = "tune-pruning"

    def __init__(self, report: TrialReport):
        self.report = report
        self.values: list[float] = []
        self.pruned = False
        self._trial: Any = None

    def _optuna_trial(self) -> Any:
        if self._trial is None:
            import optuna  # lazy: as above

            r = self.report
            storage = open_storage(r.storage)
            pruner = optuna.pruners.MedianPruner(n_startup_trials=r.startup_trials, n_warmup_steps=r.warmup_steps)
            study = optuna.load_study(study_name=r.study, storage=storage, pruner=pruner)
            trial_id = storage.get_trial_id_from_study_id_trial_number(storage.get_study_id_from_name(r.study),
                                                                        r.trial)
            self._trial = optuna.trial.Trial(study, trial_id)
        return self._trial

    def stop_requested(self) -> bool:
        return self.pruned

    @hookimpl
    def ncs_trial_end(self, learner, record):
        if self.pruned:
            return
        value = record.get(self.report.series)
        self.values.append(math.nan if value is None else float(value))
        done = record["trial"] + 1
        if done % self.report.every:
            return
        finite = [v for v in self.values if math.isfinite(v)]
        self.values = []
        if not finite:
            return
        trial = self._optuna_trial()
        trial.report(sum(finite) / len(finite), self.report.offset + done)
        if trial.should_prune():
            import optuna  # lazy: as above

            trial.study.tell(self.report.trial, state=optuna.trial.TrialState.PRUNED)
            self.pruned = True
