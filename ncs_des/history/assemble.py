"""A partial history folder read as one history: in memory, or packed into ``OUT.h5``.

:func:`assemble` builds the single-file layout of :mod:`.schema` from a
partial folder: the root from ``root.h5``, and for each run its segments
concatenated in trial order, its snapshots stacked, and its attributes from
``run.json``, ``end.json`` and the segments (``trials_done``,
``steps_total``, ``complete``).  Readers assemble into an in-memory file;
:func:`pack` assembles, compressed, into ``OUT.h5`` (written under another
name and renamed into place, so a kill while packing leaves the partial
folder as it was).
"""

from __future__ import annotations

import itertools
import os
from pathlib import Path

import h5py
import numpy as np

from .atomic import read_arrays, read_json, replacing
from .schema import END_FILE, ROOT_FILE, RUN_FILE, run_folder
from .writer import segment_files, snapshot_files

_memory = itertools.count()
_sources: dict[str, str] = {}  # in-memory file name -> the partial folder it holds


def is_partial(path) -> bool:
    """Whether ``path`` is a partial history folder."""
    path = Path(path)
    return path.is_dir() and (path / ROOT_FILE).is_file()


def run_indices(partial) -> list[int]:
    runs = Path(partial) / "runs"
    return sorted(int(p.name) for p in runs.iterdir() if p.name.isdigit()) if runs.is_dir() else []


def run_complete(partial, index: int) -> bool:
    return (run_folder(partial, index) / END_FILE).is_file()


def _put(group: h5py.Group, name: str, values: np.ndarray, compress: bool) -> None:
    values = np.asarray(values)
    if compress and values.ndim and values.size and values.dtype.kind not in "OSU":
        group.create_dataset(name, data=values, chunks=True, compression="gzip", compression_opts=4, shuffle=True)
    else:
        group.create_dataset(name, data=values)


def _copy_root(src: h5py.Group, dst: h5py.Group, compress: bool) -> None:
    dst.attrs.update(src.attrs)
    for name, obj in src.items():
        if isinstance(obj, h5py.Group):
            _copy_root(obj, dst.create_group(name), compress)
        elif obj.dtype.kind in "OSU" or not compress:
            src.copy(obj, dst, name=name)
        else:
            _put(dst, name, obj[()], compress)


def _segments(folder: Path) -> tuple[dict, dict, int, int]:
    """The run's rows, concatenated: ``(columns, trajectories, trials, steps)``.
    Segments are read from trial 0 while they follow on from each other."""
    columns, trajectories = {}, {}
    done = steps = 0
    for first, path in segment_files(folder):
        if first != done:
            break
        arrays = read_arrays(path)
        _, done, steps = (int(v) for v in arrays.pop("_segment"))
        for key, value in arrays.items():
            (trajectories if key.startswith("trajectories/") else columns).setdefault(key, []).append(value)
    return columns, trajectories, done, steps


def _assemble_run(folder: Path, g: h5py.Group, compress: bool) -> None:
    g.attrs.update(read_json(folder / RUN_FILE) if (folder / RUN_FILE).is_file() else {})
    columns, trajectories, done, steps = _segments(folder)
    g.create_group("trials")
    for key, parts in columns.items():
        group, _, name = key.partition("/")
        _put(g.require_group(group), name, np.concatenate(parts), compress)
    for key, (value,) in trajectories.items():
        _put(g.require_group("trajectories"), key.partition("/")[2], value, compress)
    snaps = [read_arrays(path) for trial, path in snapshot_files(folder) if trial <= done]
    if snaps:
        snapshots = g.create_group("snapshots")
        for key in snaps[0]:
            group, _, name = key.rpartition("/")
            _put(snapshots.require_group(group) if group else snapshots, name, np.stack([s[key] for s in snaps]), compress)
    g.attrs["trials_done"] = done
    g.attrs["steps_total"] = steps
    g.attrs["complete"] = False
    if (folder / END_FILE).is_file():
        g.attrs.update(read_json(folder / END_FILE))


def assemble(partial, dst: h5py.File, compress: bool = False) -> None:
    """Write the history in folder ``partial`` into the open file ``dst``."""
    partial = Path(partial)
    with h5py.File(partial / ROOT_FILE, "r") as root:
        _copy_root(root, dst, compress)
    runs = dst.require_group("runs")
    for index in run_indices(partial):
        _assemble_run(run_folder(partial, index), runs.create_group(str(index)), compress)


def in_memory(partial) -> h5py.File:
    """The history in folder ``partial`` as an in-memory HDF5 file (read it like ``OUT.h5``)."""
    name = f"{Path(partial).name}-{os.getpid()}-{next(_memory)}"  # HDF5 wants each open file named apart
    _sources[name] = str(partial)
    f = h5py.File(name, "w", driver="core", backing_store=False)
    assemble(partial, f)
    return f


def source_name(f: h5py.File) -> str:
    """The path an open history was read from: the partial folder's for one read :func:`in_memory`."""
    return _sources.get(f.filename, f.filename)


def pack(partial, out) -> Path:
    """Assemble ``partial`` into the compressed history file ``out``, whole or not at all."""
    out = Path(out)
    with replacing(out) as tmp:
        with h5py.File(tmp, "w") as f:
            assemble(partial, f, compress=True)
    return out
