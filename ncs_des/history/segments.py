"""Writing a history while it runs: the partial folder, one writer per run.

A run in progress is a folder, ``OUT.h5.partial/`` (layout: :mod:`.schema`):
``root.h5`` holds the scenario and the root attributes and is written once,
when the folder is made; each run writes its own files under ``runs/<i>/``,
and nothing else writes them.  Every file appears whole or not at all
(:mod:`.atomic`): per-trial rows are buffered and written every
``record.flush_every`` trials as a new *segment* file, each population
snapshot is a file, and the run's end is a file.  So a process killed at any
moment -- one job or many -- leaves every flushed trial in readable files, and
:mod:`.assemble` reads the folder as one history, or packs it into the
compressed ``OUT.h5`` when every run is done.
"""

from __future__ import annotations

import json
import re
import sys
from importlib import metadata
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from ..kernel.world import TimedWorld
from . import metadata as run_metadata
from .atomic import TMP_SUFFIX, read_json, replacing, write_arrays, write_json
from .schema import (
    BIRTHS,
    CHANGES_FIRED,
    END_FILE,
    FIRED_DTYPE,
    FORMAT,
    FORMAT_VERSION,
    LOGGED,
    ROOT_FILE,
    RUN_FILE,
    STRING,
    TRIAL_DTYPES,
)


def versions() -> dict:
    out = {"python": sys.version.split()[0]}
    for pkg in ("ncs-des", "numpy", "simpy", "pluggy", "h5py", "pymunk", "pydantic"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "absent"
    return out


def world_attrs(world) -> dict:
    """What the root of a history records of a fresh world of its scenario:
    its kind, goal's name, tick, whether its actions last, and its optimum."""
    return {
        "world_kind": world.kind,
        "goal_name": str(getattr(world, "goal_name", "goal")),
        "tick_seconds": float(world.tick_seconds),
        "actions_last": isinstance(world, TimedWorld),
        **world.optimum(),
    }


def write_root(folder: Path, loaded, runs_planned: int, world=None, selection=None, inputs=None, attrs=None) -> None:
    """The root of a new partial history: attributes, the scenario text, the
    resolved scenario.  ``world``: a fresh world of the scenario (its kind,
    tick and optimum), or ``attrs``: :func:`world_attrs` of one, taken
    already; ``selection``: the plugins that serve the run; ``inputs``:
    ``{path: sha256}`` of the files the run reads.  The ``metadata`` attribute
    (:mod:`.metadata`) is taken now: the code, the machine, the command line."""
    v = versions()
    with replacing(Path(folder) / ROOT_FILE) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["format"] = FORMAT
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["ncs_des_version"] = v["ncs-des"]
        f.attrs["versions"] = json.dumps(v, sort_keys=True)
        f.attrs["scenario_path"] = str(loaded.path)
        f.attrs["overrides"] = json.dumps(list(loaded.raw_overrides))
        f.attrs["runs_planned"] = runs_planned
        f.attrs[run_metadata.ATTRIBUTE] = json.dumps(run_metadata.collect(bool(loaded.config.record.host)))
        if attrs is None and world is not None:
            attrs = world_attrs(world)
        if attrs is not None:
            f.attrs.update(attrs)
        if selection is not None:
            f.attrs["plugins"] = json.dumps(selection.provenance(), sort_keys=True)
        if inputs is not None:
            f.attrs["inputs"] = json.dumps(inputs, sort_keys=True)
        f.create_dataset("scenario", data=loaded.text, dtype=STRING)
        f.create_dataset("scenario_resolved", data=loaded.resolved_json(), dtype=STRING)


#: the entry of a segment naming the run it belongs to (:func:`run_origin`), beside ``_segment``
ORIGIN = "_origin"
#: the attributes of ``run.json`` that tell one run from another
IDENTITY = ("run_index", "seed_entropy", "spawn_key")


def run_origin(attrs: dict) -> str:
    """The identity of a run (its index and seed, from its ``run.json`` attributes) as
    one JSON text: each segment holds it, so a segment of another run is refused."""
    return json.dumps({k: attrs.get(k) for k in IDENTITY}, sort_keys=True)


SEGMENT = re.compile(r"^seg-(\d+)\.npz$")
SNAPSHOT = re.compile(r"^snap-(\d+)\.npz$")


def segment_files(folder: Path) -> list[tuple[int, Path]]:
    """``(first trial, path)`` of a run's segments, in trial order."""
    return sorted((int(m.group(1)), p) for p in Path(folder).iterdir() if (m := SEGMENT.match(p.name)))


def snapshot_files(folder: Path) -> list[tuple[int, Path]]:
    """``(trials done, path)`` of a run's snapshots, in trial order."""
    return sorted((int(m.group(1)), p) for p in Path(folder).iterdir() if (m := SNAPSHOT.match(p.name)))


def cut(folder: Path, trial: int) -> None:
    """Bring a run's folder back to where it stood after ``trial`` trials
    (before resuming from a checkpoint taken there): later segments and
    snapshots, the end marker and left-over temporary files go."""
    folder = Path(folder)
    for first, path in segment_files(folder):
        if first >= trial:
            path.unlink()
    for done, path in snapshot_files(folder):
        if done > trial:
            path.unlink()
    for path in folder.iterdir():
        if path.name == END_FILE or path.name.endswith(TMP_SUFFIX):
            path.unlink()


class RunWriter:
    """Writes one run's records into its folder of a partial history.

    ``add`` takes each trial's record and ``fired`` each scenario change the
    run applied (before the record of the trial it fired in); rows are written
    every ``record.flush_every`` trials as a segment, with the changes fired
    in their trials, and snapshots every ``record.snapshot_every`` trials.
    ``done`` / ``steps``: the trials and steps already in the folder (a
    resumed run starts from its checkpoint's)."""

    def __init__(self, folder: Path, record_cfg, last_trial: int, attrs: dict | None = None, done: int = 0,
                 steps: int = 0):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        if attrs is not None:  # a fresh start
            cut(self.folder, 0)
            write_json(self.folder / RUN_FILE, attrs)
        known = self.folder / RUN_FILE
        self.origin = run_origin(attrs if attrs is not None else read_json(known) if known.is_file() else {})
        self.cfg = record_cfg
        self.last_trial = last_trial
        self.buffer: dict[str, list] = {}
        # "trajectories/<trial>" and "action_logs/<trial>" of the trials buffered
        self.logged: dict[str, np.ndarray] = {}
        self.changes: list[tuple[int, int, float]] = []  # (index, trial, time) of each change fired since the flush
        self.done = done
        self.steps = steps
        self.first = done  # the first trial of the rows buffered

    def add(self, record, learner) -> None:
        """One trial's record (the mapping the ``ncs_trial_end`` observers see)."""
        trial = record["trial"]
        wanted = {"action_log": self._every(self.cfg.actions_every, trial)}  # a logged action's poses: its trajectory
        wanted["trajectory"] = wanted["action_log"] or self._every(self.cfg.trajectory_every, trial)
        for key, group in LOGGED.items():
            if wanted[key] and record.get(key) is not None:
                self.logged[f"{group}/{trial}"] = np.array(record[key])
        for k, v in record.items():
            if k not in LOGGED:
                self.buffer.setdefault(k, []).append(v)
        self.done += 1
        self.steps += record["steps"]
        every = self.cfg.snapshot_every
        if every and self.done % every == 0:
            self.flush(learner)
            self.snapshot(learner)
        elif self.done - self.first >= self.cfg.flush_every:
            self.flush(learner)

    def fired(self, index: int, trial: int, time: float) -> None:
        """Scenario change ``index`` was applied in trial ``trial``, ``time``
        simulated seconds into the run (written with that trial's segment)."""
        self.changes.append((int(index), int(trial), float(time)))

    def _every(self, every: int, trial: int) -> bool:
        """Is ``trial`` one of every ``every``-th trial and the last (``every`` 0: none)?"""
        return bool(every) and (trial % every == 0 or trial == self.last_trial)

    def flush(self, learner) -> None:
        """Write the buffered rows as one segment file, with the learner's
        births since the last (its birth log is drained)."""
        if self.done == self.first:
            return
        arrays: dict[str, Any] = {"_segment": np.array([self.first, self.done, self.steps], dtype=np.int64),
                                  ORIGIN: np.array(self.origin)}
        for k, rows in self.buffer.items():
            values = np.asarray(rows, dtype=TRIAL_DTYPES.get(k, np.float64))
            # trials/ holds 1-D datasets only (scripts rely on it); a record entry
            # that is an array per trial goes to trial_arrays/
            arrays[f"{'trials' if values.ndim == 1 else 'trial_arrays'}/{k}"] = values
        arrays.update(self.logged)
        log = getattr(learner, "births", None)  # an agent that is not a Learner keeps none
        births = log.drain() if log is not None else ()
        if len(births):  # one structured array (one entry of the .npz, not one per field): the assembler splits it
            arrays[BIRTHS] = births
        if self.changes:  # as the births: one structured array
            arrays[CHANGES_FIRED] = np.array(self.changes, dtype=FIRED_DTYPE)
        write_arrays(self.folder / f"seg-{self.first:09d}.npz", arrays)
        self.buffer, self.logged, self.changes = {}, {}, []
        self.first = self.done

    def snapshot(self, learner) -> None:
        """The whole rule-base, as of now, as a snapshot file (once per trial count)."""
        path = self.folder / f"snap-{self.done:09d}.npz"
        if path.exists():
            return
        arrays = {"trial": np.array(self.done, dtype=np.int64), "step": np.array(learner.step_count, dtype=np.int64)}
        arrays.update(learner.pop.state())
        write_arrays(path, arrays)

    def end(self, learner, final_snapshot: bool) -> None:
        """The run's last trial is recorded: flush, and the final snapshot."""
        self.flush(learner)
        if final_snapshot:
            self.snapshot(learner)

    def finish(self, attrs: dict) -> None:
        """Mark the run complete with its final attributes (wall and simulated time, optimum)."""
        write_json(self.folder / END_FILE, {**attrs, "complete": True})


__all__ = ["ORIGIN", "RunWriter", "cut", "run_origin", "segment_files", "snapshot_files", "versions", "world_attrs",
           "write_root"]
