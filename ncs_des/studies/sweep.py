"""Running a study: every (point, replicate) one task, on a local process pool; resumable.

Each point's history is written as ``ncs-des run`` writes it (the partial
folder, checkpoints, packing), to ``DIR/point-NNN.h5``; every point's output
is locked for the whole sweep.  ``DIR/study.json`` records the study a folder
holds, so that a rerun of the same command resumes it (finished points and
replicates are skipped, unfinished replicates resume from their checkpoints)
and a changed study is refused rather than mixed in.  ``DIR/index.csv`` has
one row per point: its number, its name if points are listed, each grid
key's value, its file and the replicates done.
"""

from __future__ import annotations

import csv
import io
import json
from contextlib import ExitStack
from pathlib import Path

from ..errors import OutputError
from ..history.assemble import run_complete
from ..history.atomic import replacing
from ..history.schema import partial_path
from ..plugins.context import StudyPoint
from ..runs.lock import OutputLock
from ..runs.runner import Task, check_output, finish, prepare, run_tasks
from ..runs.signals import Aborted, Interrupted, at_once
from .study import Study

RECORD = "study.json"
INDEX = "index.csv"


def folder_record(out_dir: Path, what: str) -> dict | None:
    """What ``out_dir/study.json`` records (None: a new or empty folder), after
    refusing a folder that is a file, has no parent, or holds other files;
    ``what``: the kind of study, for the messages ("a study", "a tuning study")."""
    if out_dir.exists() and not out_dir.is_dir():
        raise OutputError(f"{out_dir}: is a file, not a folder; name a folder for the study with -o")
    if not out_dir.parent.is_dir():
        raise OutputError(f"{out_dir}: folder {str(out_dir.parent)!r} does not exist")
    record = out_dir / RECORD
    if not record.is_file():
        if out_dir.is_dir() and any(out_dir.iterdir()):
            raise OutputError(f"{out_dir}: holds files but no {RECORD}; {what} needs an empty or new folder")
        return None
    try:
        then = json.loads(record.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise OutputError(f"{record}: cannot be read ({exc})") from None
    if not isinstance(then, dict):
        raise OutputError(f"{record}: cannot be read (not a JSON object)")
    return then


def check_folder(out_dir: Path, study: Study) -> None:
    """Refuse a folder that is a file, has no parent, or holds another study
    (naming the first difference).  Studies are compared by what decides
    their results (scenario texts, replicates, every point's settings), not
    by the paths they were named by, so the same study resumes from any folder."""
    then = folder_record(out_dir, "a study")
    if then is None:
        return
    if then.get("kind") == "tune":
        raise OutputError(f"{out_dir}: holds a tuning study, not a sweep; use another -o")
    now = study.record()
    for key, what in (("scenario_text", "scenario"), ("replicates", "number of replicates")):
        if then.get(key) != now[key]:
            raise OutputError(f"{out_dir}: holds a study with another {what}; use another -o")
    if len(then.get("points", [])) != len(now["points"]):
        raise OutputError(f"{out_dir}: holds a study of {len(then.get('points', []))} points, this one has "
                          f"{len(now['points'])}; use another -o")
    for was, is_ in zip(then["points"], now["points"], strict=True):
        if _settings(was) != _settings(is_):
            raise OutputError(f"{out_dir}: {is_['file']} was run with {was['overrides']}, this study sets "
                              f"{is_['overrides']}; use another -o")


def _settings(point: dict) -> dict:
    """What a point's record says of its results: all but the path its scenario was named by."""
    return {k: v for k, v in point.items() if k != "scenario"}


def replicates_done(out: Path, replicates: int) -> int:
    if out.is_file():
        return replicates
    partial = partial_path(out)
    return sum(run_complete(partial, i) for i in range(replicates)) if partial.is_dir() else 0


def write_index(out_dir: Path, study: Study) -> None:
    """``index.csv``: one row per point (written whole, under another name, then renamed)."""
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(["point", *study.grid_keys, "file", "replicates_done"])
    for p in study.points:
        done = replicates_done(out_dir / p.file, study.config.replicates)
        writer.writerow([p.number, *p.cells().values(), p.file, done])
    with replacing(out_dir / INDEX) as tmp:
        tmp.write_text(text.getvalue(), encoding="utf-8")


def sweep(study: Study, out_dir, jobs: int = 1, progress=None, dask: str | None = None) -> Path:
    """Run every point of ``study`` into ``out_dir`` (made if needed), resuming
    what an earlier sweep of the same study left; return ``out_dir``.  The
    replicates run in up to ``jobs`` processes, or (``dask`` not None) on Dask:
    ``""`` a new ``LocalCluster`` of ``jobs`` workers, else the scheduler at
    that address (:mod:`.on_dask`).  A signal raises :class:`Interrupted`
    once every task in flight has checkpointed (on Dask: has been cancelled);
    outside the tasks (start-up, packing a point) it stops at once, leaving
    nothing half made (:func:`ncs_des.runs.signals.at_once`)."""
    out_dir = Path(out_dir)
    check_folder(out_dir, study)
    with at_once():
        try:
            with ExitStack() as stack:
                client = None
                if dask is not None:  # connected before anything is written
                    from .on_dask import dask_client  # lazy: dask is an optional dependency

                    client = stack.enter_context(dask_client(dask or None, jobs))
                signum = _sweep(study, out_dir, jobs, progress, stack, client)
        except Aborted as exc:
            signum = exc.signum
    if signum is not None and not out_dir.is_dir():
        raise Interrupted("before the sweep started; nothing was written", signum, then="again")
    if signum is not None:
        done = sum(replicates_done(out_dir / p.file, study.config.replicates) for p in study.points)
        total = len(study.points) * study.config.replicates
        rest = "the rest checkpointed" if dask is None else "the rest to run again from their start"
        raise Interrupted(f"{done} of {total} replicates complete, {rest}; kept in {out_dir}", signum)
    return out_dir


def _sweep(study: Study, out_dir: Path, jobs: int, progress, stack: ExitStack, client) -> int | None:
    """The sweep under ``stack`` (which holds every point's lock): the signal that stopped it, or None."""
    made = not out_dir.exists()
    out_dir.mkdir(exist_ok=True)
    try:
        for p in study.points:
            check_output(out_dir / p.file, force=False, resume=True, loaded=p.loaded)
    except OutputError:
        if made:
            out_dir.rmdir()
        raise
    with replacing(out_dir / RECORD) as tmp:  # not write_json: its sorted keys would reorder the columns of values
        tmp.write_text(json.dumps(study.record(), indent=1), encoding="utf-8")
    replicates = study.config.replicates
    tasks, open_points, skipped = [], [], 0
    for p in study.points:
        out = out_dir / p.file
        stack.enter_context(OutputLock(out))
        partial = prepare(out, p.loaded, force=False, resume=True, root=p.root)
        point = StudyPoint(p.number, p.name, tuple(p.cells().items()))
        todo = [] if partial is None else [Task(p.loaded, partial, i, point) for i in range(replicates)
                                           if not run_complete(partial, i)]
        skipped += (replicates - len(todo)) * p.loaded.config.run.trials
        tasks += todo
        if partial is not None:
            open_points.append((partial, out))
    write_index(out_dir, study)
    if progress is not None:
        progress(skipped)

    def done(task):  # the index follows the sweep (replicates done)
        write_index(out_dir, study)

    if client is None:
        signum = run_tasks(tasks, jobs, progress, done, named=True)
    else:
        from .on_dask import run_on_dask  # lazy: dask is an optional dependency

        signum = run_on_dask(client, tasks, progress, done)
    for partial, out in open_points:
        if all(run_complete(partial, i) for i in range(replicates)):
            finish(partial, out)
    write_index(out_dir, study)
    return signum
