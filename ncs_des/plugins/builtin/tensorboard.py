"""Observer ``tensorboard``: a run's per-trial scalars as TensorBoard event files, as it runs.

``[record] observers = ["tensorboard"]`` writes, for every ``every``-th trial
(``[params.tensorboard] every``, 10 by default: at 1 it costs more than 5%
of ``ncs-des bench``'s Woods1 trials), one event holding the trial's
scalars (:data:`SCALARS`, those the world records: steps or time to goal,
reward, the rule-base's mean mu, psi, omega and hidden nodes, the mean [M]
and [A] sizes, covers, GA events, and in the arena bumps, time-outs and
drops), at step = the trial's number.  The values are the record's, those the
history stores under ``runs/<i>/trials/`` (as TensorBoard's 32-bit floats).

The files go into ``OUT.tb/run-<i>/`` beside the history ``OUT.h5`` (a
sweep's point ``DIR/point-NNN.h5``: ``DIR/point-NNN.tb/run-<i>/``), or with
``dir`` set into ``DIR/<history's name>/run-<i>/``.  In a study each run also
records its point's settings as TensorBoard hparams.

Needs tensorboardX (``pip install 'ncs-des[track]'``): a scenario asking for
this observer without it is refused before anything is written.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from pydantic import Field

from ...strict import Strict
from ..base import Plugin
from ..context import RunContext
from ..hookspecs import hookimpl

#: the record's scalars logged, in this order, those present in the record
SCALARS = ("steps", "time_to_goal", "reached", "reward", "mean_fitness", "mean_mu", "mean_psi", "mean_omega",
           "mean_hidden", "mean_match_size", "mean_action_size", "covers", "ga_events", "bumps", "timeouts", "drops")
#: seconds between flushes of the event file (and at the run's end)
FLUSH_SECONDS = 5.0
#: what a scenario asking for the observer without tensorboardX is told
MISSING = "needs tensorboardX, which is not installed (pip install 'ncs-des[track]')"


class TensorBoardParams(Strict):
    dir: str = Field("", description="folder of the event files; empty: OUT.tb beside the history")
    every: int = Field(10, ge=1, description="log every Nth trial (trials 0, N, 2N, ...)")


def _installed() -> bool:
    try:
        import tensorboardX  # noqa: F401  # lazy: an optional dependency, the `track` extra
    except ImportError:
        return False
    return True


def log_folder(params: TensorBoardParams, context: RunContext) -> Path:
    """Where run ``context.run_index``'s event files go."""
    if params.dir:
        name = context.out.name.removesuffix(".h5") if context.out is not None else "run"
        base = Path(params.dir) / name
    else:
        base = context.beside(".tb") or Path("ncs-des.tb")
    return base / f"run-{context.run_index}"


class TensorBoardObserver(Plugin[TensorBoardParams]):
    """Observer ``tensorboard`` (module docstring); one instance per run.

    Events are written in this thread, through tensorboardX's record writer
    (TensorBoard's framing and checksums), from one event message made at the
    first trial and refilled at each (a new message per trial costs ~30 us,
    a refill ~4 us); the file is flushed every :data:`FLUSH_SECONDS` and at
    the run's end (and at a checkpoint), so that TensorBoard sees the run as it
    goes.  A resumed run marks where it starts again (:meth:`ncs_restore`)."""

    name = "tensorboard"
    Params = TensorBoardParams

    def __init__(self, params: TensorBoardParams):
        super().__init__(params)
        self.file: Any = None
        self.event: Any = None
        self.tags: tuple[str, ...] = ()
        self.values: list[Any] = []
        self.flushed = 0.0
        self.next_trial = 0

    @hookimpl
    def ncs_validate(self, scenario, world, n_outputs, genes):
        return None if _installed() else MISSING

    @hookimpl
    def ncs_run_start(self, learner, world, run_index, context):
        from tensorboardX.proto.event_pb2 import Event  # lazy: an optional dependency, the `track` extra
        from tensorboardX.record_writer import RecordWriter  # lazy: as above

        folder = log_folder(self.params, context)
        folder.mkdir(parents=True, exist_ok=True)
        now = time.time()
        # a new file at every start (a resumed run's too), in the order TensorBoard reads them (by name)
        self.file = RecordWriter(str(folder / f"events.out.tfevents.{int(now):010d}.ncs-des.{time.time_ns():020d}"))
        self.file.write(Event(wall_time=now, file_version="brain.Event:2").SerializeToString())
        if context.point is not None:
            from tensorboardX.summary import hparams  # lazy: as above

            hp = {"point": context.point.name, "point_number": context.point.number, **context.hparams}
            for summary in hparams(hp, {"steps": 0.0}):
                self.file.write(Event(wall_time=now, summary=summary).SerializeToString())
        self.file.flush()
        self.flushed = time.monotonic()

    def _template(self, record) -> None:
        """The event message refilled at every trial, its tags those of :data:`SCALARS` in ``record``."""
        from tensorboardX.proto.event_pb2 import Event  # lazy: as above
        from tensorboardX.proto.summary_pb2 import Summary  # lazy: as above

        self.tags = tuple(k for k in SCALARS if k in record)
        self.event = Event(summary=Summary(value=[Summary.Value(tag=k, simple_value=0.0) for k in self.tags]))
        self.values = list(self.event.summary.value)

    @hookimpl
    def ncs_trial_end(self, learner, record):
        trial = record["trial"]
        self.next_trial = trial + 1
        if trial % self.params.every:
            return
        if self.event is None:  # the record's keys are the same at every trial of a run
            self._template(record)
        for value, tag in zip(self.values, self.tags, strict=True):
            value.simple_value = record[tag]
        self.event.step = trial
        self.event.wall_time = time.time()
        self.file.write(self.event.SerializeToString())
        if time.monotonic() - self.flushed >= FLUSH_SECONDS:
            self.file.flush()
            self.flushed = time.monotonic()

    @hookimpl
    def ncs_checkpoint(self, learner):
        if self.file is not None:
            self.file.flush()
        return {"next_trial": self.next_trial}

    @hookimpl
    def ncs_restore(self, learner, state):
        """A resumed run: a ``SessionLog.START`` at the first trial it runs again,
        so that TensorBoard's loader drops what the stopped run logged after its
        checkpoint (its purge of orphaned data), and each trial shows once."""
        from tensorboardX.proto.event_pb2 import Event, SessionLog  # lazy: as above

        next_trial = state["next_trial"]
        if type(next_trial) is not int or next_trial < 0:
            raise ValueError(f"next_trial: expected an int >= 0, got {next_trial!r}")
        self.next_trial = next_trial
        start = Event(wall_time=time.time(), step=next_trial, session_log=SessionLog(status=SessionLog.START))
        self.file.write(start.SerializeToString())
        self.file.flush()

    @hookimpl
    def ncs_run_end(self, learner, world, run_index):
        if self.file is not None:
            self.file.flush()
            self.file.close()
            self.file = None
