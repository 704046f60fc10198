"""A partial history folder read as one history: in memory, or packed into ``OUT.h5``.

:func:`assemble` builds the single-file layout of :mod:`.schema` from a
partial folder: the root from ``root.h5``, and for each run its segments
concatenated in trial order, its snapshots stacked, and its attributes from
``run.json``, ``end.json`` and the segments (``trials_done``,
``steps_total``, ``complete``).  Readers assemble into an in-memory file;
:func:`pack` assembles, compressed, into ``OUT.h5`` (written under another
name and renamed into place, so a kill while packing leaves the partial
folder as it was).  Compressed datasets carry a Fletcher-32 checksum, so a
damaged chunk is found when it is read.

A folder that cannot be read as a history (a damaged ``root.h5``, a
``run.json`` that is not a JSON object, segments that do not fit together)
is a :class:`~ncs_des.errors.HistoryError` naming the folder and the file.
"""

from __future__ import annotations

import itertools
import json
import os
import zipfile
from pathlib import Path

import h5py
import numpy as np

from ..errors import HistoryError
from .atomic import read_arrays, replacing
from .names import describe
from .schema import BIRTHS, COORDINATES, END_FILE, LOGGED, ROOT_FILE, RUN_FILE, run_folder
from .writer import ORIGIN, segment_files, snapshot_files

LOGGED_GROUPS = frozenset(LOGGED.values())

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


#: what h5py raises reading a damaged file (KeyError: an object that cannot be opened;
#: TypeError: a datatype it cannot convert)
H5_ERRORS = (OSError, RuntimeError, KeyError, ValueError, TypeError)


def library_message(exc: BaseException, limit: int = 200) -> str:
    """The message of an error of h5py or numpy's loading on one line, at most
    ``limit`` characters (a KeyError's without its quotes), for a HistoryError."""
    text = str(exc.args[0]) if isinstance(exc, KeyError) and exc.args else str(exc)
    text = " ".join(text.split()) or type(exc).__name__
    return text if len(text) <= limit else text[: limit - 3] + "..."


def json_object(text: str, where: str) -> dict:
    """``text`` parsed as a JSON object; else a :class:`HistoryError`:
    ``<where> is not valid JSON (...)`` or ``<where> is JSON but not an object``."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise HistoryError(f"{where} is not valid JSON ({exc})") from None
    if not isinstance(value, dict):
        raise HistoryError(f"{where} is JSON but not an object")
    return value


def _where(partial: Path, path: Path) -> str:
    """How errors name a file of the folder: ``OUT.h5.partial: runs/0/run.json``."""
    return f"{partial}: {path.relative_to(partial)}"


def _attributes(partial: Path, path: Path) -> dict:
    """A run's ``run.json`` / ``end.json``: a JSON object of text, numbers and booleans (HDF5 attributes)."""
    where = _where(partial, path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise HistoryError(f"{where} cannot be read ({library_message(exc)})") from None
    value = json_object(text, where)
    for key, item in value.items():
        if not (isinstance(item, (str, float)) or (isinstance(item, int) and -(2**63) <= item < 2**63)):
            raise HistoryError(f"{where}: {key!r} is {json.dumps(item)[:40]}, expected text, a number or true/false")
    return value


def _arrays(partial: Path, path: Path) -> dict:
    """A segment or snapshot file of the folder (``.npz``)."""
    where = _where(partial, path)
    try:
        if not zipfile.is_zipfile(path):
            raise HistoryError(f"{where} is not an .npz file (it is damaged)")
        return read_arrays(path)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise HistoryError(f"{where} cannot be read, it is damaged ({library_message(exc)})") from None


def _joined(partial: Path, folder: Path, key: str, parts: list, join) -> np.ndarray:
    """``join(parts)`` (concatenated segments, stacked snapshots), or a HistoryError if they do not fit."""
    try:
        return join(parts)
    except ValueError:
        shapes = " and ".join(map(str, sorted({np.shape(p) for p in parts})[:3]))
        raise HistoryError(f"{_where(partial, folder)}: the files' {key} arrays do not fit together ({shapes})") from None


def _put(group: h5py.Group, name: str, values: np.ndarray, compress: bool) -> None:
    values = np.asarray(values)
    if compress and values.ndim and values.size and values.dtype.kind not in "OSU":
        group.create_dataset(
            name, data=values, chunks=True, compression="gzip", compression_opts=4, shuffle=True, fletcher32=True
        )
    else:
        group.create_dataset(name, data=values)


def _copy_root(src: h5py.Group, dst: h5py.Group, compress: bool) -> None:
    """``root.h5`` into ``dst``: read and written again, not copied by HDF5 (``H5Ocopy``
    crashes on some damaged objects); a ValueError if it holds other than groups and datasets."""
    dst.attrs.update(src.attrs)
    for name, obj in src.items():
        if isinstance(obj, h5py.Group):
            _copy_root(obj, dst.create_group(name), compress)
        elif not isinstance(obj, h5py.Dataset):
            raise ValueError(f"{name!r} is neither a group nor a dataset")
        elif obj.dtype.kind in "OSU" or not compress:
            dst.create_dataset(name, data=obj[()], dtype=obj.dtype)
        else:
            _put(dst, name, obj[()], compress)


def _segments(partial: Path, folder: Path) -> tuple[dict, dict, int, int]:
    """The run's rows, concatenated: ``(columns, logged, trials, steps)``
    (``logged``: the trajectories and action logs, by ``group/trial``).
    Segments are read from trial 0 while they follow on from each other."""
    columns, logged = {}, {}
    done = steps = 0
    for first, path in segment_files(folder):
        if first != done:
            break
        arrays = _arrays(partial, path)
        segment = np.asarray(arrays.pop("_segment", None))
        arrays.pop(ORIGIN, None)  # the run it belongs to: checked by .folder before the readers assemble
        if segment.shape != (3,) or segment.dtype.kind not in "iu":
            raise HistoryError(f"{_where(partial, path)} has no _segment = [first, next, steps]")
        _, done, steps = (int(v) for v in segment)
        log = arrays.pop(BIRTHS, None)  # the segment's births, one structured array: a column per field
        if log is not None:
            if log.dtype.names is None:
                raise HistoryError(f"{_where(partial, path)}: its {BIRTHS!r} array has no fields (the file is damaged)")
            arrays.update({f"{BIRTHS}/{name}": log[name] for name in log.dtype.names})
        for key, value in arrays.items():
            (logged if key.partition("/")[0] in LOGGED_GROUPS else columns).setdefault(key, []).append(value)
    return columns, logged, done, steps


def _assemble_run(partial: Path, folder: Path, g: h5py.Group, compress: bool) -> None:
    g.attrs.update(_attributes(partial, folder / RUN_FILE) if (folder / RUN_FILE).is_file() else {})
    columns, logged, done, steps = _segments(partial, folder)
    g.create_group("trials")
    for key, parts in columns.items():
        group, _, name = key.partition("/")
        if group not in ("trials", "trial_arrays", BIRTHS) or not name:
            raise HistoryError(f"{_where(partial, folder)}: the segments hold an unknown array {key!r}")
        if group == "trial_arrays" and name in COORDINATES:
            raise HistoryError(f"{_where(partial, folder)}: a per-trial array is named {name!r}, the name of a dimension scale")
        _put(g.require_group(group), name, _joined(partial, folder, key, parts, np.concatenate), compress)
    for key, (value,) in logged.items():
        group, _, trial = key.partition("/")
        _put(g.require_group(group), trial, value, compress)
    snaps = [_arrays(partial, path) for trial, path in snapshot_files(folder) if trial <= done]
    if snaps:
        snapshots = g.create_group("snapshots")
        for key in snaps[0]:
            group, _, name = key.rpartition("/")
            parts = [s.get(key) for s in snaps]
            if any(p is None for p in parts):
                raise HistoryError(f"{_where(partial, folder)}: a snapshot file lacks the {key!r} array")
            parent = snapshots.require_group(group) if group else snapshots
            _put(parent, name, _joined(partial, folder, key, parts, np.stack), compress)
    _scales(g, compress)
    g.attrs["trials_done"] = done
    g.attrs["steps_total"] = steps
    g.attrs["complete"] = False
    if (folder / END_FILE).is_file():
        g.attrs.update(_attributes(partial, folder / END_FILE))


def _scales(g: h5py.Group, compress: bool) -> None:
    """Make ``trials/trial`` the dimension scale of every per-trial dataset, and a copy of it
    (netCDF-4 looks for a dimension in the group and its parents, not in a sibling) that of
    ``trial_arrays/``, with a ``hidden`` scale (0 .. hidden_max) for ``hidden_counts``' columns.
    A copy, not a second link: ``visititems`` sees an object once, under one of its names."""
    trials, arrays = g["trials"], g.get("trial_arrays")
    if "trial" not in trials:
        return
    trial = trials["trial"]
    trial.make_scale("trial")
    for name, ds in trials.items():
        if name != "trial":
            ds.dims[0].attach_scale(trial)
    if arrays is None:
        return
    _put(arrays, "trial", trial[()], compress)
    arrays["trial"].make_scale("trial")
    counts = arrays.get("hidden_counts")
    if counts is not None:
        _put(arrays, "hidden", np.arange(counts.shape[1], dtype=np.int64), compress)
        arrays["hidden"].make_scale("hidden")
        counts.dims[1].attach_scale(arrays["hidden"])
    for name, ds in arrays.items():
        if name not in COORDINATES:
            ds.dims[0].attach_scale(arrays["trial"])


def _describe(f: h5py.File) -> None:
    """Every dataset's ``units`` and ``description`` attributes (:func:`.names.describe`)."""

    def visit(path, obj):
        if isinstance(obj, h5py.Dataset):
            obj.attrs["units"], obj.attrs["description"] = describe(path)

    f.visititems(visit)


def assemble(partial, dst: h5py.File, compress: bool = False) -> None:
    """Write the history in folder ``partial`` into the open file ``dst``
    (:class:`HistoryError` if the folder cannot be read as a history)."""
    partial = Path(partial)
    try:
        with h5py.File(partial / ROOT_FILE, "r") as root:
            _copy_root(root, dst, compress)
    except H5_ERRORS as exc:
        raise HistoryError(f"{partial}: {ROOT_FILE} cannot be read, it is damaged ({library_message(exc)})") from None
    runs = dst.require_group("runs")
    for index in run_indices(partial):
        _assemble_run(partial, run_folder(partial, index), runs.create_group(str(index)), compress)
    _describe(dst)


def root_scenario(partial) -> tuple[str, dict]:
    """The scenario text and the resolved scenario the root of ``partial``
    records: what its runs run, whatever the scenario file now says."""
    partial = Path(partial)
    try:
        with h5py.File(partial / ROOT_FILE, "r") as root:
            return root["scenario"].asstr()[()], json.loads(root["scenario_resolved"].asstr()[()])
    except H5_ERRORS as exc:
        raise HistoryError(f"{partial}: {ROOT_FILE} holds no readable scenario ({library_message(exc)})") from None


def in_memory(partial) -> h5py.File:
    """The history in folder ``partial`` as an in-memory HDF5 file (read it like ``OUT.h5``)."""
    name = f"{Path(partial).name}-{os.getpid()}-{next(_memory)}"  # HDF5 wants each open file named apart
    f = h5py.File(name, "w", driver="core", backing_store=False)
    try:
        assemble(partial, f)
    except BaseException:
        f.close()
        raise
    _sources[name] = str(partial)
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
