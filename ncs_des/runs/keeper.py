"""One replicate, kept: recorded trial by trial, checkpointed, stoppable, resumable.

:func:`record_run` runs replicate ``i`` of a scenario into its folder of a
partial history.  If the folder holds a checkpoint, the run resumes from it
(the rows and snapshots after it are dropped first); otherwise it starts
afresh.  Its :class:`RunKeeper` observer, called last at every trial's end,
hands the record to the run's :class:`~ncs_des.history.segments.RunWriter`
(and each scenario change applied, as it fires: ``changes_fired``),
writes a checkpoint when one is due (``record.checkpoint_every`` trials, or
``record.checkpoint_seconds`` of wall time; every trial for a world whose
class sets ``checkpoints_every_trial``, a robot's, whose link may be lost
mid-trial) or when the run is asked to stop,
and then tells the kernel to stop.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from ..history.metadata import utc_now
from ..history.schema import CHECKPOINT_FILE, PARTIAL_SUFFIX, run_folder
from ..history.segments import RunWriter, cut
from ..kernel.simulation import Start
from ..plugins.context import RunContext, StudyPoint, TrialReport
from ..plugins.hookspecs import hookimpl
from ..plugins.pruning import PruningObserver
from . import checkpoint
from .build import build_run, run_replicate, run_seed


class RunKeeper:
    """Observer of one run: records each trial, checkpoints, stops when asked.

    ``save(next_trial)`` writes a checkpoint; ``stop_requested()`` says that
    the run should end at this trial boundary."""

    name = "run-keeper"

    def __init__(self, writer: RunWriter, record_cfg, last_trial: int, save, stop_requested):
        self.writer = writer
        self.every = record_cfg.checkpoint_every
        self.seconds = record_cfg.checkpoint_seconds
        self.final_snapshot = record_cfg.snapshot_final
        self.last_trial = last_trial
        self.save = save
        self.stop_requested = stop_requested
        self.stopped = False
        self.finished = False
        self.saved_at = time.monotonic()

    def _due(self, trial: int) -> bool:
        if self.every:
            return (trial + 1) % self.every == 0
        return time.monotonic() - self.saved_at >= self.seconds

    @hookimpl(trylast=True)  # after every other observer: a checkpoint then includes what they did this trial
    def ncs_trial_end(self, learner, record):
        self.writer.add(record, learner)
        trial = record["trial"]
        if trial == self.last_trial:
            self.finished = True
            return
        stop = self.stop_requested()
        if stop or self._due(trial):
            self.writer.flush(learner)
            self.save(trial + 1)
            self.saved_at = time.monotonic()
            self.stopped = stop

    @hookimpl
    def ncs_change(self, trial, index, time):
        self.writer.fired(index, trial, time)

    def should_stop(self) -> bool:
        return self.stopped

    @hookimpl
    def ncs_run_end(self, learner, world, run_index):
        if self.finished:
            self.writer.end(learner, self.final_snapshot)


class Progress:
    """Observer reporting finished trials to ``report(n)`` every ``every`` trials."""

    name = "progress"

    def __init__(self, report, every: int = 100):
        self.report = report
        self.every = every
        self.pending = 0

    @hookimpl
    def ncs_trial_end(self, learner, record):
        self.pending += 1
        if self.pending >= self.every:
            self.report(self.pending)
            self.pending = 0

    @hookimpl
    def ncs_run_end(self, learner, world, run_index):
        if self.pending:
            self.report(self.pending)
            self.pending = 0


def run_context(partial, index: int, point: StudyPoint | None = None, out=None) -> RunContext:
    """The context of replicate ``index`` written into ``partial`` (its
    history: ``partial`` without ``.partial``, unless ``out`` is given)."""
    partial = Path(partial)
    if out is None:
        out = partial.with_name(partial.name.removesuffix(PARTIAL_SUFFIX))
    return RunContext(index, Path(out), partial, point)


def record_run(loaded, index: int, partial, report=None, stop_requested=None, point: StudyPoint | None = None,
               out=None, tuning: TrialReport | None = None) -> bool:
    """Run (or resume) replicate ``index`` into its folder of ``partial``.
    ``report(n)``: progress, in trials; ``stop_requested()``: asked at each
    trial boundary; ``point``: the study point it belongs to, and ``out``
    the history it is for (by default ``partial`` without ``.partial``), for
    the observers' context (:func:`run_context`); ``tuning``: where a tuning
    trial's run reports to (a :class:`~ncs_des.plugins.pruning.PruningObserver`
    then watches it, and stops it when the trial is pruned).  Returns True when the run
    completed, False when it stopped at a checkpoint."""
    cfg = loaded.config
    folder = run_folder(partial, index)
    saved_file = folder / CHECKPOINT_FILE
    saved = checkpoint.load(saved_file) if saved_file.is_file() else None
    last = cfg.run.trials - 1
    if saved is None:
        seq = run_seed(cfg.run.seed, index)
        attrs = {"run_index": index, "seed_entropy": str(seq.entropy), "spawn_key": str(list(seq.spawn_key)),
                 "started": utc_now()}
        writer = RunWriter(folder, cfg.record, last, attrs=attrs)
        start, spent = Start(), 0.0
    else:
        cut(folder, saved.done)
        writer = RunWriter(folder, cfg.record, last, done=saved.done, steps=saved.steps)
        start, spent = Start(saved.next_trial, saved.now), saved.wall_seconds
    t0 = time.perf_counter()
    state: dict[str, Any] = {}

    def save(next_trial):
        checkpoint.save(saved_file, learner=state["learner"], world=state["world"], pm=state["pm"],
                        next_trial=next_trial, now=int(env.now), done=writer.done, steps=writer.steps,
                        wall_seconds=spent + time.perf_counter() - t0)  # fmt: skip

    asked = stop_requested or (lambda: False)
    pruning = PruningObserver(tuning) if tuning is not None else None
    keeper = RunKeeper(writer, cfg.record, last, save,
                       asked if pruning is None else (lambda: asked() or pruning.stop_requested()))
    observers = [keeper] + ([Progress(report)] if report else []) + ([pruning] if pruning is not None else [])
    replicate = build_run(loaded, index, observers, births=cfg.record.births)
    world, pm, learner = replicate
    if world.checkpoints_every_trial:  # a robot: a lost link leaves the last trial boundary
        keeper.every = 1
    env = world.clock(start.now)  # the world's time: simulated, or a robot's wall clock
    if saved is not None:
        checkpoint.restore(saved, world, learner, cfg.run.trials)
    checkpoint.check_state(world, round_trip=False)
    state.update(world=world, pm=pm, learner=learner)
    started = (lambda: checkpoint.restore_plugins(pm, learner, saved)) if saved is not None else None
    try:
        run_replicate(loaded, index, replicate, start, keeper.should_stop, env, cfg.record.actions_every > 0, started,
                      run_context(partial, index, point, out))
    finally:
        world.close()  # a world on a link lets go of it (a robot is stopped)
    if keeper.stopped:
        return False
    wall = spent + time.perf_counter() - t0
    writer.finish({"wall_seconds": wall, "finished": utc_now(), "sim_time": int(env.now),
                   "sim_seconds": env.now * world.tick_seconds, **world.optimum()})
    saved_file.unlink(missing_ok=True)
    return True
