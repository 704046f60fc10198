"""Running a scenario: replicates, parallel jobs, one output, nothing lost.

``run_scenario`` holds the output's lock (:mod:`.lock`) for its whole life,
writes the history as the partial folder ``OUT.h5.partial/`` -- each
replicate into its own files, in this process or (``jobs > 1``) in spawned
worker processes, each resumable from its checkpoints (:mod:`.keeper`) --
and packs the folder into ``OUT.h5`` when every replicate is done.  SIGINT
and SIGTERM stop it gracefully (:mod:`.signals`): every run in flight
checkpoints at its next trial boundary and nothing more starts;
``resume=True`` (``--resume``) then carries on, and refuses a scenario, a
``--set`` value, an input file or a package version that is not the one the
partial history ran with.  Outside the trial loop a signal stops at once
(:func:`.signals.at_once`): in start-up nothing is left half made, in packing
the packed file is removed and the partial folder kept.  The partial folder is
made with a marker (:mod:`.partial`); ``--force`` deletes and ``--resume``
continues only a folder ncs-des wrote.

The jobs are modules of their own: checking the scenario (:mod:`.validation`),
the output (:mod:`.output`), what ``--resume`` finds (:mod:`.resume`),
preparing the partial folder (:mod:`.prepare`), packing it (:mod:`.finish`)
and the worker processes (:mod:`.pool`); their names stay importable from here.
A caller that checks before it runs (``ncs-des run``: before its progress bar)
hands :func:`run_scenario` the :class:`Ready` it got from :func:`get_ready`,
and nothing is checked twice.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, NamedTuple

from ..config.loading import Loaded
from ..errors import ContractBroken
from ..history.assemble import is_partial, run_complete
from ..history.schema import CHECKPOINT_FILE, PARTIAL_SUFFIX, partial_path, run_folder
from . import checkpoint
from .finish import finish
from .inputs import input_files
from .keeper import record_run
from .lock import OutputLock
from .output import check_output
from .partial import MARKER, made_here
from .pool import run_parallel
from .prepare import prepare, remove
from .resume import check_resumable, resume_state
from .signals import Aborted, Interrupted, Stopper, at_once
from .task import Task
from .validation import Checked, check, validate


class Ready(NamedTuple):
    """A run checked, once, before anything is written (:func:`get_ready`):
    the scenario (:class:`~.validation.Checked`) and the output it may write."""

    checked: Checked
    out: Path
    force: bool
    resume: bool

    def fits(self, loaded: Loaded, out: Path, force: bool, resume: bool) -> bool:
        """Whether this is the check of that run."""
        return self.checked.loaded is loaded and (self.out, self.force, self.resume) == (Path(out), force, resume)


def get_ready(checked: Checked, out, force: bool = False, resume: bool = False) -> Ready:
    """The output check of a run of ``checked.loaded`` into ``out``
    (:func:`~.output.check_output`; ``resume`` with nothing to resume is
    refused), after the scenario's check (:func:`~.validation.check`)."""
    check_output(Path(out), force, resume, checked.loaded, start_if_none=False)
    return Ready(checked, Path(out), force, resume)


def _kept(partial: Path, runs: int) -> str:
    """What a stopped run kept, in words: complete runs, runs at a checkpoint, runs not started."""
    complete, saved, fresh = [], [], []
    for i in range(runs):
        ckpt = run_folder(partial, i) / CHECKPOINT_FILE
        if run_complete(partial, i):
            complete.append(str(i))
        elif ckpt.is_file():
            saved.append(f"run {i} checkpointed after trial {checkpoint.saved_trial(ckpt):,}")
        else:
            fresh.append(str(i))
    if len(complete) == runs:
        return f"every run complete, not yet packed into {partial.name.removesuffix(PARTIAL_SUFFIX)}"
    parts = [f"run{'s' if len(complete) > 1 else ''} {', '.join(complete)} complete"] if complete else []
    parts += saved
    if fresh:
        parts.append(f"run{'s' if len(fresh) > 1 else ''} {', '.join(fresh)} not started")
    return "; ".join(parts)


def run_scenario(loaded: Loaded, out, force: bool = False, jobs: int = 1, progress=None, resume: bool = False, say=None,
                 complete=None, ready: Ready | None = None) -> Path:
    """Run every replicate of ``loaded`` into history file ``out``; return its path.

    ``progress(n)`` is called with counts of finished trials; ``say(text)``
    with notes for the user (a stale lock taken over); ``complete(text)``
    (else ``say``) when ``resume`` finds the history complete already.
    ``resume`` with nothing to resume is refused.  A signal raises
    :class:`Interrupted`: in the trial loop once every run in flight has
    checkpointed, elsewhere at once (its ``then`` says what continues it).
    ``ready``: this run's checks, done already (:func:`get_ready`); else they
    are done here."""
    out = Path(out)
    runs = loaded.config.run.runs
    made: dict[str, Any] = {"partial": None, "finished": False}
    with at_once():
        try:
            if ready is None or not ready.fits(loaded, out, force, resume):
                ready = get_ready(check(loaded, folder=out.parent, root=not resume), out, force, resume)
            with OutputLock(out) as lock:
                if lock.stale is not None and say is not None:
                    say(f"took over the lock of {out} left by pid {lock.stale}, which is no longer running")
                partial = made["partial"] = prepare(out, loaded, force, resume, complete or say, ready.checked.root)
                if partial is None:
                    return out
                todo = [Task(loaded, partial, i) for i in range(runs) if not run_complete(partial, i)]
                if progress is not None and len(todo) < runs:
                    progress((runs - len(todo)) * loaded.config.run.trials)
                signum = run_tasks(todo, jobs, progress)
                if signum is not None:
                    raise Interrupted(f"{_kept(partial, runs)}; kept in {partial}", signum)
                finish(partial, out, made)
        except Aborted as exc:
            raise _stopped(exc.signum, out, made, resume, runs) from None
    return out


def _stopped(signum: int, out: Path, made: dict, resume: bool, runs: int) -> Interrupted:
    """A signal outside the trial loop, as an :class:`Interrupted` saying what is left."""
    partial = partial_path(out)
    if made["finished"]:
        return Interrupted(f"the run had finished: {out} is complete", signum, then="nothing")
    if made["partial"] is not None or (is_partial(partial) and (resume or made_here(partial))):
        return Interrupted(f"{_kept(partial, runs)}; kept in {partial}", signum)
    return Interrupted("before the run started; nothing was written", signum, then="again")


def run_tasks(tasks: list[Task], jobs: int = 1, progress=None, done=None, named: bool = False) -> int | None:
    """Run ``tasks`` (of one scenario, or of a study's points), in this process
    or in up to ``jobs`` worker processes; the signal that stopped them, or
    None.  Every task checkpoints into its partial folder, so a stopped one
    resumes where it was.  ``done(task)`` is called as each task completes.
    A task's error is raised (after the others have stopped); with ``named``,
    its message begins with the task's history and run (:meth:`Task.failed`)."""
    done = done or (lambda task: None)
    if jobs <= 1 or len(tasks) <= 1:
        return _run_here(tasks, progress, done, named)
    return run_parallel(tasks, min(jobs, len(tasks)), progress, done, named)


def _run_here(tasks, progress, done, named) -> int | None:
    """The tasks one after another in this process; the signal that stopped them, or None."""
    with Stopper() as stopper:
        try:
            for task in tasks:
                if stopper.requested():
                    break
                try:
                    finished = record_run(task.loaded, task.index, task.partial, progress, stopper.requested,
                                          task.point, tuning=task.tuning)
                except Exception as exc:
                    if not named and not isinstance(exc, ContractBroken):  # a breach names its run, as a worker's does
                        raise
                    raise task.failed(exc, history=named) from exc
                if finished:
                    done(task)
        except Aborted as exc:
            return exc.signum
        return stopper.signum


__all__ = ["MARKER", "Ready", "Task", "check_output", "check_resumable", "finish", "get_ready", "input_files",
           "prepare", "remove", "resume_state", "run_scenario", "run_tasks", "validate"]
