"""Writing run histories to HDF5 (the layout: :mod:`.schema`).

Rows are buffered and appended ``record.flush_every`` trials at a time to
chunked, resizable datasets, and the file is flushed after each append.  The
file being written is ``OUT.partial``, and it is written **uncompressed**: a
chunk that grows is then rewritten in place, whereas a compressed chunk that
grows is moved, and a process killed mid-append can leave older metadata
pointing at reused space ("filter returned failure during read").  Measured:
killing a writer at random points 20 times left 11 gzip files unreadable and
0 uncompressed ones (SWMR mode also survived, but forbids adding runs or
updating attributes while open).  On a clean finish :func:`pack` copies the
partial file into ``OUT`` with every array compressed, and only then is the
partial file removed, so an existing history is never overwritten by a run
that did not finish.
"""

from __future__ import annotations

import json
import sys
from importlib import metadata

import h5py
import numpy as np

from ..plugins.hookspecs import hookimpl
from ..worlds.base import TimedWorld
from .schema import FORMAT, FORMAT_VERSION, STRING, TRIAL_DTYPES


def versions() -> dict:
    out = {"python": sys.version.split()[0]}
    for pkg in ("ncs-des", "numpy", "simpy", "pluggy", "h5py", "pymunk", "pydantic"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "absent"
    return out


def init_file(f: h5py.File, loaded, runs_planned: int, world=None, selection=None) -> None:
    """Root attributes and the scenario text of a new history file.

    ``world``: a fresh world of the scenario (its kind, tick and optimum);
    ``selection``: the plugins that serve the run (their provenance)."""
    v = versions()
    f.attrs["format"] = FORMAT
    f.attrs["format_version"] = FORMAT_VERSION
    f.attrs["ncs_des_version"] = v["ncs-des"]
    f.attrs["versions"] = json.dumps(v, sort_keys=True)
    f.attrs["scenario_path"] = str(loaded.path)
    f.attrs["runs_planned"] = runs_planned
    if world is not None:
        f.attrs["world_kind"] = world.kind
        f.attrs["tick_seconds"] = float(world.tick_seconds)
        f.attrs["actions_last"] = isinstance(world, TimedWorld)
        f.attrs.update(world.optimum())
    if selection is not None:
        f.attrs["plugins"] = json.dumps(selection.provenance(), sort_keys=True)
    f.create_dataset("scenario", data=loaded.text, dtype=STRING)
    f.create_dataset("scenario_resolved", data=loaded.resolved_json(), dtype=STRING)
    f.require_group("runs")


def _append(group: h5py.Group, name: str, values: np.ndarray) -> None:
    """Append rows along axis 0, creating a chunked resizable dataset first."""
    values = np.asarray(values)
    if name not in group:
        chunk = (max(1, min(1024, 2 ** 20 // max(1, values[0].nbytes))),) + values.shape[1:]
        group.create_dataset(
            name,
            shape=(0,) + values.shape[1:],
            maxshape=(None,) + values.shape[1:],
            dtype=values.dtype,
            chunks=chunk,
        )
    ds = group[name]
    n = ds.shape[0]
    ds.resize(n + len(values), axis=0)
    ds[n:] = values


class RunRecorder:
    """Observer plugin that writes one run into ``runs/<index>`` of an open file.

    Per-trial records are buffered and appended every ``flush_every`` trials;
    population snapshots are taken every ``snapshot_every`` trials and after
    the last one."""

    def __init__(self, f: h5py.File, index: int, record_cfg, attrs: dict, last_trial: int = -1):
        self.name = f"history-run-{index}"
        self.file = f
        self.group = f.require_group(f"runs/{index}")
        self.trials = self.group.require_group("trials")
        self.group.attrs.update(attrs)
        self.group.attrs["run_index"] = index
        self.group.attrs["complete"] = False
        self.group.attrs["trials_done"] = 0
        self.cfg = record_cfg
        self.last_trial = last_trial
        self.buffer = {}
        self.done = 0
        self.steps = 0

    @hookimpl
    def ncs_trial_end(self, learner, record):
        trajectory = record.get("trajectory")
        if trajectory is not None and self._wants_trajectory(record["trial"]):
            self.group.require_group("trajectories").create_dataset(str(record["trial"]), data=trajectory)
        for k, v in record.items():
            if k != "trajectory":
                self.buffer.setdefault(k, []).append(v)
        self.done += 1
        self.steps += record["steps"]
        every = self.cfg.snapshot_every
        if every and self.done % every == 0:
            self.flush()
            self.snapshot(learner)
        elif len(self.buffer["trial"]) >= self.cfg.flush_every:
            self.flush()

    def _wants_trajectory(self, trial: int) -> bool:
        every = self.cfg.trajectory_every
        return bool(every) and (trial % every == 0 or trial == self.last_trial)

    def flush(self) -> None:
        if not self.buffer:
            return
        for k, rows in self.buffer.items():
            values = np.asarray(rows, dtype=TRIAL_DTYPES.get(k, np.float64))
            # trials/ holds 1-D datasets only (scripts rely on it); a record entry
            # that is an array per trial goes to trial_arrays/
            group = self.trials if values.ndim == 1 else self.group.require_group("trial_arrays")
            _append(group, k, values)
        self.buffer = {}
        self.group.attrs["trials_done"] = self.done
        self.group.attrs["steps_total"] = self.steps
        self.file.flush()

    def snapshot(self, learner) -> None:
        """Append the whole rule-base, as of now, to ``snapshots/``."""
        pop = learner.pop
        snap = self.group.require_group("snapshots")
        if "trial" in snap and snap["trial"].shape[0] and snap["trial"][-1] == self.done:
            return  # already taken at this trial
        _append(snap, "trial", np.array([self.done], dtype=np.int64))
        _append(snap, "step", np.array([learner.step_count], dtype=np.int64))
        for k, v in pop.state().items():
            group, _, name = k.rpartition("/")
            _append(snap.require_group(group) if group else snap, name, v[None])
        self.file.flush()

    @hookimpl
    def ncs_run_end(self, learner, world, run_index):
        self.flush()
        if self.cfg.snapshot_final:
            self.snapshot(learner)

    def finish(self, wall_seconds: float, world=None, sim_ticks: int | None = None) -> None:
        """Mark the run complete; with ``world`` and ``sim_ticks``, store the
        simulated time and the world's optimum as it stands at the end."""
        if world is not None and sim_ticks is not None:
            self.group.attrs["sim_time"] = sim_ticks
            self.group.attrs["sim_seconds"] = sim_ticks * world.tick_seconds
            self.group.attrs.update(world.optimum())
        self.group.attrs["wall_seconds"] = wall_seconds
        self.group.attrs["complete"] = True
        self.file.flush()


def pack(src, dst) -> None:
    """Copy history ``src`` into a new file ``dst``, compressing every array."""
    with h5py.File(src, "r") as s, h5py.File(dst, "w") as d:
        _pack_group(s, d)


def _pack_group(src: h5py.Group, dst: h5py.Group) -> None:
    dst.attrs.update(src.attrs)
    for name, obj in src.items():
        if isinstance(obj, h5py.Group):
            _pack_group(obj, dst.create_group(name))
        elif obj.shape == () or obj.size == 0 or obj.dtype.kind in "OSU":
            src.copy(obj, dst, name=name)
        else:
            out = dst.create_dataset(
                name, data=obj[...], chunks=True, compression="gzip", compression_opts=4, shuffle=True
            )
            out.attrs.update(obj.attrs)


__all__ = ["FORMAT", "FORMAT_VERSION", "RunRecorder", "init_file", "pack"]
