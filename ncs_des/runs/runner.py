"""Running a scenario: replicates, parallel jobs, one output file.

Each replicate is built and seeded by :mod:`.build`.  With ``jobs > 1`` each replicate runs in its own process (spawned, never forked
with a file open) and writes its own HDF5 file; the parent copies each
finished run into the one output file and deletes the part.  The output is
written as ``OUT.partial`` (uncompressed, so a kill cannot corrupt it) and
packed into a compressed ``OUT`` only when every run finished.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import os
import shutil
import time
from pathlib import Path

import h5py
import numpy as np

from ..config.loading import Loaded, load
from ..errors import OutputError, ScenarioError
from ..history.writer import RunRecorder, init_file, pack
from ..plugins.hookspecs import hookimpl
from ..plugins.registry import select
from ..worlds.changes import replay
from ..worlds.registry import make_world
from .build import execute, run_seed


def validate(loaded: Loaded) -> None:
    """Check what loading cannot: the world (its map) and every change,
    applied in order to a scratch world, before any output exists.  (Loading
    checked every key, and every selected plugin against the hooks.)  Errors
    name the scenario file and the key."""
    cfg = loaded.config
    try:
        replay(make_world(cfg.world, loaded.base_dir, np.random.default_rng(0)), cfg.changes)
    except ScenarioError as exc:
        raise ScenarioError(f"{loaded.path}: {exc}") from None


class Progress:
    """Observer reporting finished trials to ``report(n)`` every ``every`` trials."""

    def __init__(self, report, every: int = 100):
        self.name = "progress"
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


def record_run(loaded: Loaded, index: int, f: h5py.File, report=None) -> None:
    """Run replicate ``index`` and write it into ``runs/<index>`` of ``f``."""
    seq = run_seed(loaded.config.run.seed, index)
    attrs = {"seed_entropy": str(seq.entropy), "spawn_key": str(list(seq.spawn_key))}
    recorder = RunRecorder(f, index, loaded.config.record, attrs, loaded.config.run.trials - 1)
    observers = [recorder] + ([Progress(report)] if report else [])
    t0 = time.perf_counter()
    world, learner, env = execute(loaded, index, observers)
    recorder.finish(time.perf_counter() - t0, world, env.now)


def _worker(path: str, overrides: list, index: int, part: str, queue) -> int:
    """Process entry point: one replicate into its own file ``part``."""
    loaded = load(path, overrides)
    report = (lambda n: queue.put(n)) if queue is not None else None
    with h5py.File(part, "w") as f:
        init_file(f, loaded, 1)
        record_run(loaded, index, f, report)
    return index


def prepare_output(out: Path, force: bool) -> Path:
    """Refuse to clobber, check the folder is writable; return the partial path."""
    partial = out.with_name(out.name + ".partial")
    for path in (out, partial):
        if path.exists() and not path.is_file():
            raise OutputError(f"{path}: is a folder, not a history file; name a file with -o")
    if out.exists() and not force:
        raise OutputError(f"{out}: exists; pass --force to replace it (it is kept until the new run finishes)")
    if partial.exists() and not force:
        raise OutputError(f"{partial}: a partial history from an unfinished run is there; pass --force to discard it")
    if out.parent.exists() and not out.parent.is_dir():
        raise OutputError(f"{out}: {str(out.parent)!r} is a file, not a folder")
    if not out.parent.is_dir():
        raise OutputError(f"{out}: folder {str(out.parent)!r} does not exist")
    if not os.access(out.parent, os.W_OK):
        raise OutputError(f"{out}: folder {str(out.parent)!r} is not writable")
    return partial


def run_scenario(loaded: Loaded, out, force: bool = False, jobs: int = 1, progress=None) -> Path:
    """Run every replicate of ``loaded`` into history file ``out``.

    ``progress(n)`` is called with counts of finished trials.  Returns the
    path written.  On an exception or Ctrl-C the partial file is left behind
    with every trial appended so far."""
    validate(loaded)
    out = Path(out)
    partial = prepare_output(out, force)
    runs = loaded.config.run.runs
    parts_dir = out.with_name(out.name + ".partial.d")
    try:
        f = h5py.File(partial, "w")
    except OSError as exc:
        raise OutputError(f"{partial}: cannot create: {exc}") from None
    with f:
        world = make_world(loaded.config.world, loaded.base_dir, np.random.default_rng(0))
        init_file(f, loaded, runs, world, select(loaded.config))
        if jobs <= 1 or runs == 1:
            for i in range(runs):
                record_run(loaded, i, f, progress)
        else:
            _run_parallel(loaded, f, parts_dir, min(jobs, runs), progress)
    shutil.rmtree(parts_dir, ignore_errors=True)
    packing = out.with_name(out.name + ".packing")
    pack(partial, packing)
    os.replace(packing, out)
    partial.unlink()
    return out


def _run_parallel(loaded: Loaded, f: h5py.File, parts_dir: Path, jobs: int, progress) -> None:
    parts_dir.mkdir(exist_ok=True)
    ctx = mp.get_context("spawn")
    with ctx.Manager() as manager:
        queue = manager.Queue() if progress else None
        with cf.ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
            futures = {
                pool.submit(_worker, str(loaded.path), loaded.raw_overrides, i, str(parts_dir / f"run-{i}.h5"), queue): i
                for i in range(loaded.config.run.runs)
            }
            pending = set(futures)
            while pending:
                done, pending = cf.wait(pending, timeout=0.25, return_when=cf.FIRST_COMPLETED)
                _drain(queue, progress)
                for fut in sorted(done, key=futures.get):
                    i = fut.result()
                    part = parts_dir / f"run-{i}.h5"
                    with h5py.File(part, "r") as src:
                        src.copy(src[f"runs/{i}"], f["runs"], name=str(i))
                    f.flush()
                    part.unlink()
            _drain(queue, progress)


def _drain(queue, progress) -> None:
    if queue is None:
        return
    while not queue.empty():
        progress(queue.get())
