"""A study's replicates as Dask tasks (``ncs-des sweep --dask [ADDRESS]``).

A task is pure: the loaded scenario (its text, ``--set`` values and every
file it reads held in it, so a worker needs no shared disk) and the
replicate's index in; the files of the replicate's run folder out, as bytes.
The worker runs the replicate in a scratch folder of its own; the client is
the only process that writes to the study's folder, putting each finished
replicate's files in place under a temporary name and renaming the folder
whole.  A replicate is a task from its start: one interrupted (a killed
worker, a stopped sweep) is run again from trial 0, which gives the same
files, since its seeds depend only on the scenario and its index.  Dask
retries a task whose worker died.  A signal to the client cancels the
unfinished tasks and keeps the finished replicates.

Needs the ``dask`` extra (``pip install 'ncs-des[dask]'``); the workers need
ncs-des, and any plugin package the study uses, installed.
"""

from __future__ import annotations

import logging
import os
import shutil
import signal
import tempfile
import time
from contextlib import ExitStack, contextmanager
from pathlib import Path

from ..errors import NcsError
from ..history.atomic import TMP_SUFFIX, fsync_path
from ..history.schema import CHECKPOINT_FILE, PARTIAL_SUFFIX, run_folder
from ..runs.keeper import record_run
from ..runs.signals import Aborted, Stopper

#: times Dask reruns a task whose worker died before giving up
RETRIES = 3
#: how often the client looks for finished tasks (and at a signal)
POLL_SECONDS = 0.1
#: how long the client keeps trying to reach the scheduler at ``--dask ADDRESS`` before giving up
CONNECT_SECONDS = 5.0


def replicate_files(loaded, index: int, point=None, out=None, tuning=None) -> dict[str, bytes]:
    """Run replicate ``index`` of ``loaded`` here, in a scratch folder; the
    files of its run folder by name (not the checkpoint).  ``point`` and
    ``out`` (the history it is for) are its observers' context: an observer's
    own files go beside ``out``, on a disk the worker shares, or nowhere;
    ``tuning``: a tuning trial's report (its storage must be on a disk the worker shares)."""
    with tempfile.TemporaryDirectory(prefix="ncs-des-task-") as scratch:
        record_run(loaded, index, Path(scratch), point=point, out=out, tuning=tuning)
        folder = run_folder(scratch, index)
        return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.name != CHECKPOINT_FILE}


def _history(partial: Path) -> Path:
    return partial.with_name(partial.name.removesuffix(PARTIAL_SUFFIX))


def put_replicate(partial: Path, index: int, files: dict[str, bytes]) -> None:
    """Put a finished replicate's files into its run folder of ``partial``:
    written and synced in a temporary folder, which then replaces the run
    folder whole (as :mod:`ncs_des.history.atomic` does for a file)."""
    folder = run_folder(partial, index)
    fresh = folder.with_name(f".{folder.name}{TMP_SUFFIX}")
    if fresh.exists():
        shutil.rmtree(fresh)
    fresh.mkdir(parents=True)
    for name, data in files.items():
        (fresh / name).write_bytes(data)
        fsync_path(fresh / name)
    fsync_path(fresh)
    if folder.exists():
        shutil.rmtree(folder)
    fresh.rename(folder)
    fsync_path(folder.parent)


@contextmanager
def dask_client(address: str | None, jobs: int):
    """A client of a new ``LocalCluster`` of ``jobs`` single-threaded worker
    processes, or of the scheduler at ``address``; both closed afterwards.
    The local workers log only critical messages (their warnings and
    tracebacks when a stopped sweep cancels their tasks are Dask's, not the
    user's), and so does this process's ``distributed`` logger while the
    local cluster lives (its nannies are here: a worker lost to a signal would
    be "Restarting worker"); with a scheduler's address, only while closing.
    A scheduler not reached within :data:`CONNECT_SECONDS` is a one-line :class:`NcsError`.
    The local cluster's processes ignore SIGINT and SIGTERM (:func:`_without_stop_signals`)."""
    try:
        from distributed import Client, LocalCluster  # lazy: dask is an optional dependency
    except ImportError:
        raise NcsError("--dask: Dask is not installed (pip install 'ncs-des[dask]')") from None
    cluster = None
    with ExitStack() as stack:
        if address:
            try:
                client = Client(address, timeout=f"{CONNECT_SECONDS}s")
            except OSError as exc:
                raise NcsError(f"--dask {address}: cannot reach the scheduler ({exc})") from None
        else:
            # read by each worker process at its start
            stack.enter_context(_environment(DASK_LOGGING__DISTRIBUTED="critical"))
            stack.enter_context(_quiet(logging.getLogger("distributed")))
            # dashboard_address ":0": any free port: no "8787 is in use" warning
            cluster = _without_stop_signals(LocalCluster, n_workers=jobs, threads_per_worker=1, processes=True,
                                            dashboard_address=":0")  # fmt: skip
            client = Client(cluster)
        try:
            yield client
        finally:
            with _quiet(logging.getLogger("distributed")):
                client.close()
                if cluster is not None:
                    cluster.close()


@contextmanager
def _environment(**values):
    previous = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in previous.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


@contextmanager
def _quiet(logger):
    level = logger.level
    logger.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        logger.setLevel(level)


def _without_stop_signals(start, *args, **kwargs):
    """``start(...)`` with SIGINT ignored and SIGTERM blocked, so that the
    processes it starts inherit that: Ctrl-C, or a batch scheduler's SIGTERM,
    sent to the whole process group, stops the sweep through the client (which
    cancels the tasks and closes the cluster, its nannies stopping their workers
    by message), not the workers in a traceback.  A SIGTERM that came meanwhile
    is pending, and delivered here once the block is lifted; a Ctrl-C in those
    moments is lost (the cluster's start, a second or two).  Where a worker
    still gets a SIGTERM (the block is per thread, and Dask starts its processes
    from threads of its own), its nanny's "Restarting worker" is kept quiet
    (:func:`dask_client`)."""
    previous_int = signal.signal(signal.SIGINT, signal.SIG_IGN)
    previous_mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM})
    try:
        return start(*args, **kwargs)
    finally:
        signal.signal(signal.SIGINT, previous_int)
        signal.pthread_sigmask(signal.SIG_SETMASK, previous_mask)


def run_on_dask(client, tasks, progress=None, done=None) -> int | None:
    """Run ``tasks`` (:class:`ncs_des.runs.runner.Task`) through ``client``;
    the signal that stopped them, or None.  Each finished replicate is put in
    place as it arrives (then ``done(task)``).  SIGINT or SIGTERM cancels the
    tasks not finished (they will run again from their start) and keeps every
    replicate that had finished."""
    futures = {}
    with Stopper() as stopper:  # in place before the first task is submitted
        try:
            for t in tasks:
                futures[client.submit(replicate_files, t.loaded, t.index, t.point,
                                      _history(t.partial), t.tuning, retries=RETRIES, pure=False)] = t
            while futures and not stopper.requested():
                ready = [f for f in futures if f.done()]
                if not ready:
                    time.sleep(POLL_SECONDS)
                for future in ready:
                    task = futures.pop(future)
                    try:
                        files = future.result()  # a task's exception is raised here
                    except Exception as exc:
                        raise task.failed(exc) from exc
                    put_replicate(task.partial, task.index, files)
                    if progress is not None:
                        progress(task.loaded.config.run.trials)
                    if done is not None:
                        done(task)
        except Aborted as exc:
            stopper.signum = exc.signum
        finally:
            if futures:
                client.cancel(list(futures))
        return stopper.signum

