"""Replicates in worker processes: up to ``jobs`` at once, nothing lost on a stop.

:func:`run_parallel` runs tasks (:class:`~.task.Task`) each in a worker
process of its own (:mod:`.worker`, a fresh interpreter in its own process
group), reading the lines each writes on its stdout (progress, an error).  A
signal (:class:`~.signals.Stopper`) or a worker's error stops the others at
their next checkpoint (:data:`~.worker.STOP_SIGNAL`), and nothing more starts;
a second signal kills them.
"""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
from typing import IO, cast

from ..errors import NcsError, RunFailed
from .signals import Aborted, Stopper
from .task import Task
from .worker import EXIT_STOPPED, STOP_SIGNAL

#: seconds the pool waits for a worker's line before it looks at signals and ended workers again
POLL_SECONDS = 0.2


def start_worker(task: Task, report: bool) -> subprocess.Popen:
    """A worker process running ``task`` (reporting progress when ``report``), its stdout not blocking."""
    spec = {"scenario": str(task.loaded.path), "overrides": list(task.loaded.raw_overrides), "index": task.index,
            "partial": str(task.partial), "report": report, "parent": os.getpid(),
            "point": None if task.point is None else [task.point.number, task.point.name,
                                                      [list(kv) for kv in task.point.settings]],
            "tuning": None if task.tuning is None else task.tuning.as_list()}  # fmt: skip
    # the parent's packages, as it sees them
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
    proc = subprocess.Popen(  # -P: no working directory before them, so a folder holding another ncs_des is not read
        [sys.executable, "-P", "-m", "ncs_des.runs.worker", json.dumps(spec)],
        stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, env=env,
        # its own group: a Ctrl-C at the terminal is the parent's to pass on, even as the worker starts
        process_group=0,
    )
    os.set_blocking(cast(IO[bytes], proc.stdout).fileno(), False)  # (a pipe: stdout=PIPE)
    return proc


class Pool:
    """The worker processes of one :func:`run_parallel` call and what they said."""

    def __init__(self, tasks, jobs: int, progress, done, named: bool):
        self.tasks, self.jobs, self.progress, self.done, self.named = tasks, jobs, progress, done, named
        self.running: dict[int, subprocess.Popen] = {}  # task number -> process
        self.pending = list(enumerate(tasks))
        self.errors: list[Exception] = []
        self.lines: dict[int, bytes] = {}  # task number -> its unfinished line
        self.stopping = False
        self.stopper = Stopper(on_second=self.kill_all)  # the handler only notes a signal; each turn passes it on

    def kill_all(self) -> None:
        for proc in self.running.values():
            proc.kill()

    def stop_all(self) -> None:
        """Nothing more starts; every worker running checkpoints and stops at its next trial boundary."""
        self.stopping = True
        self.pending.clear()
        for proc in self.running.values():
            if proc.poll() is None:
                proc.send_signal(STOP_SIGNAL)

    def fail(self, index: int, exc: Exception) -> None:
        self.errors.append(self.tasks[index].failed(exc, history=self.named))

    def read(self, index: int, proc: subprocess.Popen) -> None:
        """Take what worker ``index`` wrote, and answer each whole line of it."""
        chunk = cast(IO[bytes], proc.stdout).read() or b""
        self.lines[index] = self.lines.get(index, b"") + chunk
        *whole, self.lines[index] = self.lines[index].split(b"\n")
        for line in whole:
            kind, _, value = line.decode().partition(" ")
            if kind == "progress" and self.progress is not None:
                self.progress(json.loads(value))
            elif kind == "error":
                self.fail(index, NcsError(json.loads(value)))
            elif kind == "failed":
                self.fail(index, RunFailed(json.loads(value)))

    def ended(self, index: int, proc: subprocess.Popen) -> None:
        """Worker ``index`` is gone: its last lines read, its task done, or its failure noted."""
        self.read(index, proc)
        cast(IO[bytes], proc.stdout).close()
        del self.running[index]
        stopped = (self.stopping or self.stopper.requested()) and proc.returncode in (-STOP_SIGNAL, -signal.SIGTERM)
        # ^ a worker stopped before its handlers were in place (a SIGTERM to every process of a job)
        if proc.returncode == 0:
            self.done(self.tasks[index])
        elif proc.returncode not in (2, EXIT_STOPPED) and not stopped:
            self.fail(index, RunFailed(f"its process ended with status {proc.returncode} (see above)"))

    def turn(self) -> None:
        """One turn of the loop: pass a signal on, start workers up to ``jobs``,
        wait up to :data:`POLL_SECONDS` for a line, read every worker, note
        those that ended; a worker's error stops the others."""
        if self.stopper.requested() and not self.stopping:
            self.stop_all()
        while self.pending and len(self.running) < self.jobs:
            number, task = self.pending.pop(0)
            self.running[number] = start_worker(task, self.progress is not None)
        select.select([cast(IO[bytes], p.stdout) for p in self.running.values()], [], [], POLL_SECONDS)
        for index, proc in list(self.running.items()):
            self.read(index, proc)
            if proc.poll() is not None:
                self.ended(index, proc)
        if self.errors and not self.stopping:
            self.stop_all()

    def run(self) -> int | None:
        """Run every task; the signal that stopped them, or None.  The first
        error is raised once every worker is gone."""
        with self.stopper as stopper:
            try:
                while self.pending or self.running:
                    self.turn()
            except Aborted as exc:
                self._kill_and_wait(close=False)
                return exc.signum
            except BaseException:  # an error of this process (a progress callback's): no worker is left writing
                self._kill_and_wait(close=True)
                raise
        if self.errors:
            raise self.errors[0]
        return stopper.signum

    def _kill_and_wait(self, close: bool) -> None:
        self.kill_all()
        for proc in self.running.values():
            proc.wait()
            if close:
                cast(IO[bytes], proc.stdout).close()


def run_parallel(tasks, jobs: int, progress=None, done=None, named: bool = False) -> int | None:
    """The tasks in up to ``jobs`` worker processes (:mod:`ncs_des.runs.worker`),
    each reporting on its stdout; the signal that stopped them, or None.  A
    worker's error stops the others at their next checkpoint and is raised
    once they are gone (with ``named``, its message begins with the task's
    history and run)."""
    return Pool(tasks, jobs, progress, done or (lambda task: None), named).run()
