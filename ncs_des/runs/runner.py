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
"""

from __future__ import annotations

import hashlib
import json
import os
import select
import shutil
import signal
import subprocess
import sys
from pathlib import Path
from typing import IO, Any, NamedTuple, cast

import h5py
import numpy as np

from ..config.loading import Loaded
from ..errors import ContractBroken, NcsError, OutputError, RunFailed, ScenarioError, one_line
from ..history.assemble import is_partial, pack, run_complete
from ..history.atomic import TMP_SUFFIX, fsync_path, read_json, write_json
from ..history.schema import CHECKPOINT_FILE, FORMAT_VERSION, PARTIAL_SUFFIX, ROOT_FILE, partial_path, run_folder
from ..history.segments import versions, write_root
from ..kernel.changes import replay
from ..plugins.registry import select as select_plugins
from ..plugins.validation import check_combination
from ..worlds.check import check_third_party
from ..worlds.registry import make_world, world_class
from . import checkpoint
from .keeper import record_run
from .lock import OutputLock, lock_path, refuse_if_held
from .memory import check_disk, check_memory, describe_disk
from .partial import MARKER, PACKED, STAMP, check_ours, made_here, mark, stamp_of
from .signals import Aborted, Interrupted, Stopper, at_once, deferred, pause_at
from .worker import EXIT_STOPPED, STOP_SIGNAL


def validate(loaded: Loaded, parallel: int = 1, folder=None) -> str | None:
    """Check what loading cannot: the world (its map), that it can be
    checkpointed, every change, applied in order to a scratch world, that
    ``parallel`` replicates at once fit in memory, a package's world kind its
    short check_world, and (``folder``: where the history will be written) that
    its history fits on that disk (:mod:`.memory`), before any output exists.
    (Loading checked every key, and every selected plugin against the hooks.)
    Errors name the scenario file and the key.  Returns the history's
    estimated size against the free disk, as text (None without ``folder``)."""
    cfg = loaded.config
    try:
        world = make_world(cfg.world, loaded.base_dir, np.random.default_rng(0))
        check_combination(cfg, world)  # each plugin's ncs_validate
        checkpoint.check_state(world)
        replay(world, cfg.changes)
        check_memory(cfg, world, parallel)
        check_third_party(cfg.world, loaded.base_dir)  # a package's world kind: a short seeded check_world
        if folder is not None:
            return describe_disk(*check_disk(cfg, world, folder), folder)
        return None
    except ScenarioError as exc:
        raise ScenarioError(f"{loaded.path}: {exc}") from None
    except NcsError as exc:
        raise ScenarioError(f"{loaded.path}: {exc}") from None


def input_files(loaded: Loaded) -> list[Path]:
    """The files a run reads: the scenario, and the world's own (a maze's map)."""
    cfg = loaded.config.world
    return [loaded.path, *world_class(cfg.kind).input_files(cfg, loaded.base_dir)]


def _digests(loaded: Loaded) -> dict:
    return {str(p): hashlib.sha256(Path(p).read_bytes()).hexdigest() for p in input_files(loaded) if Path(p).is_file()}


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def check_output(out: Path, force: bool = False, resume: bool = False, loaded: Loaded | None = None,
                 start_if_none: bool = True) -> None:
    """Refuse, before anything is written, an output the run may not write:
    an input of the run, a folder, an existing history (without ``--force``),
    a partial history (without ``--resume`` or ``--force``), a folder named
    like the partial history that ncs-des did not write (:mod:`.partial`), a
    missing or unwritable folder; and ``--resume`` with nothing to resume
    unless ``start_if_none`` (a sweep's points start when they are new)."""
    out = Path(out)
    partial = partial_path(out)
    refuse_if_held(out)
    inputs = input_files(loaded) if loaded is not None else []
    if loaded is not None:
        for source in inputs:
            for target in (out, partial, lock_path(out)):
                if _same_file(target, Path(source)) or Path(os.path.abspath(target)) == Path(os.path.abspath(source)):
                    raise OutputError(f"{out}: {target.name} would overwrite {source}, an input of this run; choose another -o")
    if out.is_dir():
        raise OutputError(f"{out}: is a folder, not a history file; name a file with -o")
    if out.exists() and not out.is_file():
        raise OutputError(f"{out}: is not a regular file (a device, a pipe or a socket); name a history file with -o")
    if force and resume:
        raise OutputError(f"{out}: --force discards what --resume would continue; give one of them")
    if out.exists() and not force and not resume:
        raise OutputError(f"{out}: exists; pass --force to replace it (it is kept until the new run finishes)")
    if os.path.lexists(partial):
        check_ours(partial, inputs, "continue" if resume else "discard" if force else "touch")
    if resume:
        resume_state(out, loaded, start_if_none)
    elif os.path.lexists(partial) and not force:
        if not is_partial(partial):
            raise OutputError(f"{partial}: is not a whole partial history (it has no {ROOT_FILE}); pass --force to discard it")
        raise OutputError(
            f"{partial}: a partial history from an unfinished run is there; "
            f"pass --resume to continue it or --force to discard it"
        )
    if out.parent.exists() and not out.parent.is_dir():
        raise OutputError(f"{out}: {str(out.parent)!r} is a file, not a folder")
    if not out.parent.is_dir():
        raise OutputError(f"{out}: folder {str(out.parent)!r} does not exist")
    if not os.access(out.parent, os.W_OK):
        raise OutputError(f"{out}: folder {str(out.parent)!r} is not writable")


def resume_state(out: Path, loaded: Loaded | None, start_if_none: bool = True) -> str:
    """What ``--resume`` finds at ``out``: ``"continue"`` (a partial history),
    ``"finished"`` (``out`` complete beside the partial folder it was packed
    from: a stop or a kill came while the run finished), ``"complete"``
    (``out`` and no partial folder), ``"fresh"`` (nothing, and
    ``start_if_none``); anything else is refused in one line."""
    out, partial = Path(out), partial_path(out)
    there = os.path.lexists(partial)
    if out.is_file() and (not there or _packed_from(partial, out, loaded)):
        return "finished" if there else "complete"
    if is_partial(partial):
        return "continue"
    if there:
        raise OutputError(f"{partial}: cannot resume: it has no {ROOT_FILE} (half deleted?); pass --force to discard it")
    if start_if_none:
        return "fresh"
    raise OutputError(f"{out}: nothing to resume (neither {partial.name} nor {out.name} is there); run without --resume")


def _packed_from(partial: Path, out: Path, loaded: Loaded | None) -> bool:
    """Whether history ``out`` is the packing of ``partial``: the file its stamp
    names; or, for a partial folder half deleted before stamps existed (no root
    file left), a history of the same scenario text and ``--set`` values."""
    try:
        if (partial / STAMP).is_file():
            return read_json(partial / STAMP) == stamp_of(out)
        if (partial / ROOT_FILE).exists() or loaded is None:
            return False
        with h5py.File(out, "r") as f:
            return f["scenario"].asstr()[()] == loaded.text and json.loads(f.attrs.get("overrides", "[]")) == list(loaded.raw_overrides)
    except (OSError, ValueError, KeyError, TypeError):
        return False


def _first_line_difference(a: str, b: str) -> str:
    for n, (x, y) in enumerate(zip(a.splitlines(), b.splitlines()), start=1):
        if x != y:
            return f"line {n} is {x!r} here, {y!r} there"
    return f"it has {len(a.splitlines())} lines here, {len(b.splitlines())} there"


def check_resumable(partial: Path, loaded: Loaded) -> None:
    """Refuse to resume a partial history with anything that could change its
    results: the first difference is named."""
    with h5py.File(partial / ROOT_FILE, "r") as root:
        attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in root.attrs.items()}
        text = root["scenario"].asstr()[()]
    where = f"{partial}: cannot resume"
    if int(attrs.get("format_version", 0)) != FORMAT_VERSION:
        raise OutputError(f"{where}: it was written in history format {attrs.get('format_version')}, this is {FORMAT_VERSION}")
    then, now = json.loads(attrs["versions"]), versions()
    for package in sorted(set(then) | set(now)):
        if then.get(package) != now.get(package):
            raise OutputError(f"{where}: it ran with {package} {then.get(package)}, this is {package} {now.get(package)}")
    if text != loaded.text:
        raise OutputError(f"{where}: the scenario {loaded.path} differs from the one it ran ({_first_line_difference(loaded.text, text)})")
    given, ran = list(loaded.raw_overrides), json.loads(attrs.get("overrides", "[]"))
    if given != ran:
        raise OutputError(f"{where}: the --set values differ: {given} here, {ran} there")
    for path, digest in json.loads(attrs.get("inputs", "{}")).items():
        if _digests(loaded).get(path) != digest:
            raise OutputError(f"{where}: the input {path} has changed since it started")
    then, now = json.loads(attrs.get("plugins", "{}")), select_plugins(loaded.config).provenance()
    for stage in sorted(set(then.get("stages", {})) | set(now["stages"])):
        was, is_ = then.get("stages", {}).get(stage), now["stages"].get(stage)
        if was != is_:
            raise OutputError(f"{where}: stage {stage} was served by {_served(was)}, now it would be by {_served(is_)}")
    if then.get("observers", []) != now["observers"]:
        raise OutputError(f"{where}: the observers were {[_served(o) for o in then.get('observers', [])]}, now {[_served(o) for o in now['observers']]}")
    for i in range(loaded.config.run.runs):  # read as data before any run resumes: a bad one is refused now, in one line
        saved = run_folder(partial, i) / CHECKPOINT_FILE
        if saved.is_file():
            checkpoint.load(saved)


def _served(provenance: dict | None) -> str:
    if provenance is None:
        return "nothing"
    return f"{provenance['plugin']} ({provenance['package']} {provenance['version']})"


def prepare(out: Path, loaded: Loaded, force: bool, resume: bool, say=None) -> Path | None:
    """Under the output's lock: the partial folder to write (made afresh, or
    checked for resuming); None when ``resume`` finds the history complete
    already (``say(text)`` is told which: complete, or complete beside the
    partial folder a stop left while finishing, which is then removed)."""
    out = Path(out)
    partial = partial_path(out)
    for left in out.parent.glob(f".{out.name}.*{TMP_SUFFIX}"):  # a killed packing's or start's (we hold the lock)
        if left.is_dir():
            shutil.rmtree(left)
        else:
            left.unlink()
    if os.path.lexists(partial):  # again, under the lock: the folder may have changed since check_output
        check_ours(partial, input_files(loaded), "continue" if resume else "discard")
    state = resume_state(out, loaded) if resume else None
    if state == "continue":
        check_resumable(partial, loaded)
        return partial
    if state == "finished":
        remove(partial)
        if say is not None:
            say(f"{out}: complete already (a stop came while it was put in place); removed {partial.name}")
        return None
    if state == "complete":
        if say is not None:
            say(f"{out}: complete already; nothing to resume")
        return None
    if os.path.lexists(partial):  # --force, on a folder check_output accepted as ncs-des's
        remove(partial)
    # made under another name and renamed: the folder appears with its root file and marker, or not at all
    fresh = partial.with_name(f".{partial.name}.{os.getpid()}{TMP_SUFFIX}")
    world = make_world(loaded.config.world, loaded.base_dir, np.random.default_rng(0))
    try:
        fresh.mkdir()
        mark(fresh)
        write_root(fresh, loaded, loaded.config.run.runs, world, select_plugins(loaded.config), _digests(loaded))
        pause_at("prepare")
        os.rename(fresh, partial)
        fsync_path(partial.parent)
    except OSError as exc:
        raise OutputError(f"{partial}: cannot write: {exc.strerror or exc}") from None
    finally:
        if fresh.exists():
            shutil.rmtree(fresh)
    return partial


def remove(partial: Path) -> None:
    """Delete a partial folder: renamed away first (one step), so a stop or a
    kill while it is deleted leaves a temporary name the next run removes,
    not a half-deleted partial history."""
    gone = partial.with_name(f".{partial.name}.{os.getpid()}{TMP_SUFFIX}")
    if os.path.lexists(gone):
        shutil.rmtree(gone)
    os.rename(partial, gone)
    fsync_path(partial.parent)
    shutil.rmtree(gone)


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
                 complete=None) -> Path:
    """Run every replicate of ``loaded`` into history file ``out``; return its path.

    ``progress(n)`` is called with counts of finished trials; ``say(text)``
    with notes for the user (a stale lock taken over); ``complete(text)``
    (else ``say``) when ``resume`` finds the history complete already.
    ``resume`` with nothing to resume is refused.  A signal raises
    :class:`Interrupted`: in the trial loop once every run in flight has
    checkpointed, elsewhere at once (its ``then`` says what continues it)."""
    out = Path(out)
    runs = loaded.config.run.runs
    made: dict[str, Any] = {"partial": None, "finished": False}
    with at_once():
        try:
            validate(loaded, folder=out.parent)
            check_output(out, force, resume, loaded, start_if_none=False)
            with OutputLock(out) as lock:
                if lock.stale is not None and say is not None:
                    say(f"took over the lock of {out} left by pid {lock.stale}, which is no longer running")
                partial = made["partial"] = prepare(out, loaded, force, resume, complete or say)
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


def finish(partial: Path, out: Path, made: dict | None = None) -> None:
    """Pack a partial folder whose runs are all complete into ``out``, then
    remove it.  The packed file is made inside the folder, stamped, renamed to
    ``out``, and the folder is then removed (:func:`remove`): a stop or a kill
    at any moment leaves the partial folder (``--resume`` packs it again), or
    ``out`` beside the folder it was packed from (``--resume`` knows it by the
    stamp, and removes the folder), or ``out`` alone.  A signal while packing
    removes the packed file and is raised; one after ``out`` is in place is held
    until the folder is gone (``made["finished"]`` is then True)."""
    packed = partial / PACKED
    try:
        pack(partial, packed)
        write_json(partial / STAMP, stamp_of(packed))
        pause_at("packing")
    except BaseException:
        packed.unlink(missing_ok=True)
        raise
    with deferred():
        os.replace(packed, out)
        fsync_path(out.parent)
        if made is not None:
            made["finished"] = True
        pause_at("finishing")
        remove(partial)


class Task(NamedTuple):
    """One replicate to run: replicate ``index`` of ``loaded`` into the partial folder ``partial``."""

    loaded: Loaded
    partial: Path
    index: int  # type: ignore[assignment]  # (a field shadowing tuple.index; its name is kept)

    def failed(self, exc: BaseException, history: bool = True) -> Exception:
        """``exc``, raised by this task, as an error whose message begins with
        the run it came from, and its history (a study's tasks write many)."""
        where = f"run {self.index}"
        if history:
            where = f"{self.partial.name.removesuffix(PARTIAL_SUFFIX)} {where}"
        if isinstance(exc, NcsError):
            return NcsError(f"{where}: {exc}")
        return RunFailed(f"{where}: {one_line(exc)}")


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
    return _run_parallel(tasks, min(jobs, len(tasks)), progress, done, named)


def _run_here(tasks, progress, done, named) -> int | None:
    """The tasks one after another in this process; the signal that stopped them, or None."""
    with Stopper() as stopper:
        try:
            for task in tasks:
                if stopper.requested():
                    break
                try:
                    finished = record_run(task.loaded, task.index, task.partial, progress, stopper.requested)
                except Exception as exc:
                    if not named and not isinstance(exc, ContractBroken):  # a breach names its run, as a worker's does
                        raise
                    raise task.failed(exc, history=named) from exc
                if finished:
                    done(task)
        except Aborted as exc:
            return exc.signum
        return stopper.signum


def _start_worker(task: Task, report: bool) -> subprocess.Popen:
    spec = {"scenario": str(task.loaded.path), "overrides": list(task.loaded.raw_overrides), "index": task.index,
            "partial": str(task.partial), "report": report, "parent": os.getpid()}  # fmt: skip
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}  # the parent's packages, as it sees them
    proc = subprocess.Popen(  # -P: no working directory before them, so a folder holding another ncs_des is not read
        [sys.executable, "-P", "-m", "ncs_des.runs.worker", json.dumps(spec)],
        stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, env=env,
        process_group=0,  # its own group: a Ctrl-C at the terminal is the parent's to pass on, even as the worker starts
    )
    os.set_blocking(cast(IO[bytes], proc.stdout).fileno(), False)  # (a pipe: stdout=PIPE)
    return proc


def _run_parallel(tasks, jobs, progress, done, named) -> int | None:
    """The tasks in up to ``jobs`` worker processes
    (:mod:`ncs_des.runs.worker`), each reporting on its stdout; the signal that
    stopped them, or None.  A worker's error stops the others at their next
    checkpoint and is raised once they are gone."""
    running: dict[int, Any]  # subprocess.Popen, their stdout a pipe
    lines: dict[int, bytes]
    running, pending, errors, lines = {}, list(enumerate(tasks)), [], {}  # running: task number -> process
    state = {"stopping": False}

    def kill_all():
        for proc in running.values():
            proc.kill()

    def stop_all():
        state["stopping"] = True
        pending.clear()
        for proc in running.values():
            if proc.poll() is None:
                proc.send_signal(STOP_SIGNAL)

    def fail(index, exc):
        errors.append(tasks[index].failed(exc, history=named))

    def read(index, proc):
        chunk = proc.stdout.read() or b""
        lines[index] = lines.get(index, b"") + chunk
        *whole, lines[index] = lines[index].split(b"\n")
        for line in whole:
            kind, _, value = line.decode().partition(" ")
            if kind == "progress" and progress is not None:
                progress(json.loads(value))
            elif kind == "error":
                fail(index, NcsError(json.loads(value)))
            elif kind == "failed":
                fail(index, RunFailed(json.loads(value)))

    # the handler only notes the signal; the loop, awake every 0.2 s, passes it on
    with Stopper(on_second=kill_all) as stopper:
        try:
            while pending or running:
                if stopper.requested() and not state["stopping"]:
                    stop_all()
                while pending and len(running) < jobs:
                    number, task = pending.pop(0)
                    running[number] = _start_worker(task, progress is not None)
                select.select([p.stdout for p in running.values()], [], [], 0.2)
                for index, proc in list(running.items()):
                    read(index, proc)
                    if proc.poll() is not None:
                        read(index, proc)
                        proc.stdout.close()
                        del running[index]
                        stopped = (state["stopping"] or stopper.requested()) and proc.returncode in (-STOP_SIGNAL, -signal.SIGTERM)
                        # ^ a worker stopped before its handlers were in place (a SIGTERM to every process of a job)
                        if proc.returncode == 0:
                            done(tasks[index])
                        elif proc.returncode not in (2, EXIT_STOPPED) and not stopped:
                            fail(index, RunFailed(f"its process ended with status {proc.returncode} (see above)"))
                if errors and not state["stopping"]:
                    stop_all()
        except Aborted as exc:
            kill_all()
            for proc in running.values():
                proc.wait()
            return exc.signum
        except BaseException:  # an error of this process (a progress callback's): no worker is left writing
            kill_all()
            for proc in running.values():
                proc.wait()
                proc.stdout.close()
            raise
    if errors:
        raise errors[0]
    return stopper.signum


__all__ = ["MARKER", "Task", "check_output", "check_resumable", "finish", "input_files", "prepare", "remove", "resume_state",
           "run_scenario", "run_tasks", "validate"]
