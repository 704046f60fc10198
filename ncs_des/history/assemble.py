"""A partial history folder read as one history: in memory, or packed into ``OUT.h5``.

:func:`assemble` builds the single-file layout of :mod:`.schema` from a
partial folder: the root from ``root.h5``, and for each run its segments
concatenated in trial order, its snapshots stacked, and its attributes from
``run.json``, ``end.json`` and the segments (``trials_done``,
``steps_total``, ``complete``).  Readers assemble into an in-memory file;
:func:`pack` assembles, compressed, into ``OUT.h5`` (written under another
name and renamed into place, so a kill while packing leaves the partial
folder as it was).  Assembling streams: each run's files are read one at a
time into datasets created at their final shape, so memory stays within
:data:`ROWS_BUFFER` and :data:`SNAPSHOT_BUFFER` however many segments and
snapshots a run holds.  Every dataset of ``OUT.h5`` is checksummed
(:mod:`.checksum`): compressed ones carry a Fletcher-32 checksum, so a
damaged chunk is found when it is read; the others (scalars, strings, empty
arrays) a ``sha256`` attribute.

A folder that cannot be read as a history (a damaged ``root.h5``, a
``run.json`` that is not a JSON object, segments that do not fit together)
is a :class:`~ncs_des.errors.HistoryError` naming the folder and the file.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import warnings
import zipfile
from pathlib import Path
from typing import Any, NamedTuple, cast

import h5py
import numpy as np

from ..errors import HistoryError
from . import checksum, metadata
from .atomic import json_object, read_arrays, replacing
from .names import describe
from .schema import BIRTHS, COORDINATES, END_FILE, FIELD_LOGS, LOGGED, ROOT_FILE, RUN_FILE, run_folder, where_in
from .segments import ORIGIN, segment_files, snapshot_files

LOGGED_GROUPS = frozenset(LOGGED.values())

_memory = itertools.count()
_sources: dict[str, str] = {}  # in-memory file name -> the partial folder it holds


def is_partial(path) -> bool:
    """Whether ``path`` is a partial history folder."""
    path = Path(path)
    return path.is_dir() and (path / ROOT_FILE).is_file()


def started_runs(partial) -> list[int]:
    """The runs of a partial folder that have begun (a ``runs/<i>/`` folder), sorted; not
    :func:`ncs_des.history.reader.run_indices`, the runs a history holds."""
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


def _attributes(partial: Path, path: Path) -> dict:
    """A run's ``run.json`` / ``end.json``: a JSON object of text, numbers and booleans (HDF5 attributes)."""
    where = where_in(partial, path)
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
    where = where_in(partial, path)
    try:
        if not zipfile.is_zipfile(path):
            raise HistoryError(f"{where} is not an .npz file (it is damaged)")
        return read_arrays(path)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise HistoryError(f"{where} cannot be read, it is damaged ({library_message(exc)})") from None


def _filtered(shape: tuple, dtype: np.dtype, compress: bool) -> bool:
    """Whether a dataset of ``shape`` and ``dtype`` is stored compressed and Fletcher-32 checksummed
    (every one of ``OUT.h5`` but scalars, empty arrays and variable-length strings: those carry
    a :mod:`.checksum` attribute instead)."""
    return bool(compress and len(shape) and math.prod(shape) and dtype.kind not in "OU")


def _create(group: h5py.Group, name: str, shape: tuple, dtype: np.dtype, compress: bool, chunks=True) -> h5py.Dataset:
    """An empty dataset, filled part by part (:func:`_seal` it when full)."""
    if _filtered(shape, dtype, compress):
        return group.create_dataset(
            name, shape=shape, dtype=dtype, chunks=chunks, compression="gzip", compression_opts=4, shuffle=True,
            fletcher32=True,
        )  # fmt: skip
    return group.create_dataset(name, shape=shape, dtype=dtype)


def _seal(ds: h5py.Dataset, compress: bool) -> None:
    """A packed dataset without a Fletcher-32 filter gets its checksum attribute (:func:`.checksum.seal`)."""
    if compress:
        checksum.seal(ds)


def _put(group: h5py.Group, name: str, values: np.ndarray, compress: bool) -> None:
    values = np.asarray(values)
    if _filtered(values.shape, values.dtype, compress):
        ds = group.create_dataset(
            name, data=values, chunks=True, compression="gzip", compression_opts=4, shuffle=True, fletcher32=True
        )
    else:
        ds = group.create_dataset(name, data=values)
    _seal(ds, compress)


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
            _seal(dst.create_dataset(name, data=obj[()], dtype=obj.dtype), compress)
        else:
            _put(dst, name, obj[()], compress)


# ------------------------------------------------ packing by streaming
# A run is packed in two passes over its files.  The first reads what the
# datasets' final shapes need: each segment's member names, its _segment
# (its trials) and its births' count, and the header (shape, dtype) of an
# array the first time its name is met.  The second creates each dataset at
# its final shape and writes the files into it as they are read, a bounded
# buffer at a time (:data:`ROWS_BUFFER`, :data:`SNAPSHOT_BUFFER`), checking
# that each file's arrays fit the plan.  So memory does not grow with the
# number of segments or snapshots, and the datasets are those of
# concatenating and stacking the files whole (same names, shapes, dtypes,
# maxshape, values and attributes).

#: the most bytes of per-trial rows and births packing buffers before writing them (default 16 MiB)
ROWS_BUFFER = 16 << 20
#: the most bytes of snapshots packing buffers at once (a run's snapshot arrays are written in blocks
#: of snapshots, as many as fit in this, whole chunks at a time; default 64 MiB)
SNAPSHOT_BUFFER = 64 << 20


def _header(fp) -> tuple[tuple, np.dtype] | None:
    """``(shape, dtype)`` from an ``.npy`` member's header (None: a header version read only by loading)."""
    version = np.lib.format.read_magic(fp)
    read = {(1, 0): np.lib.format.read_array_header_1_0, (2, 0): np.lib.format.read_array_header_2_0}.get(version)
    if read is None:
        return None
    shape, _, dtype = read(fp)
    return tuple(shape), dtype


def _headers(partial: Path, path: Path, wanted) -> dict[str, tuple[tuple, np.dtype] | None]:
    """``{name: (shape, dtype)}`` of the arrays of a segment or snapshot file, read from the headers of
    those in ``wanted(name)`` (the others: None), without loading any; the errors of :func:`_arrays`."""
    where = where_in(partial, path)
    try:
        if not zipfile.is_zipfile(path):
            raise HistoryError(f"{where} is not an .npz file (it is damaged)")
        out = {}
        with zipfile.ZipFile(path) as z:
            for info in z.infolist():
                name = info.filename.removesuffix(".npy")
                found = None
                if wanted(name):
                    with z.open(info) as fp:
                        found = _header(fp)
                    if found is None:  # a rare header version: load the array to learn its shape
                        a = _arrays(partial, path)[name]
                        found = a.shape, a.dtype
                    if found[1].hasobject:
                        raise ValueError("Object arrays cannot be loaded when allow_pickle=False")
                out[name] = found
        return out
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise HistoryError(f"{where} cannot be read, it is damaged ({library_message(exc)})") from None


def _segment_range(partial: Path, path: Path) -> tuple[int, int, int]:
    """``(first, next, steps)`` of a segment: its ``_segment`` array."""
    try:
        with np.load(path, allow_pickle=False) as data:
            segment = np.asarray(data["_segment"]) if "_segment" in data.files else np.asarray(None)
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as exc:
        raise HistoryError(f"{where_in(partial, path)} cannot be read, it is "
                           f"damaged ({library_message(exc)})") from None
    if segment.shape != (3,) or segment.dtype.kind not in "iu":
        raise HistoryError(f"{where_in(partial, path)} has no _segment = [first, next, steps]")
    first, done, steps = (int(v) for v in segment)
    return first, done, steps


def _log_fields(partial: Path, path: Path, dtype: np.dtype, log: str = BIRTHS) -> tuple:
    """The fields of a segment's structured ``log`` array (the births, the changes fired)."""
    if dtype.names is None:
        raise HistoryError(f"{where_in(partial, path)}: its {log!r} array has no fields (the file is damaged)")
    return dtype.names



def _misfit(partial: Path, folder: Path, key: str, shapes) -> HistoryError:
    shown = " and ".join(map(str, sorted(set(shapes))[:3]))
    return HistoryError(f"{where_in(partial, folder)}: the files' {key} arrays do not fit together ({shown})")


class _Column:
    """One dataset filled from the files in order: its plan (the ``row`` shape and ``dtype`` of its
    first file, its ``total`` rows), then its dataset, the rows written and the parts buffered."""

    ds: Any  # an h5py.Dataset, once created
    parts: list[np.ndarray]

    def __init__(self, row: tuple, dtype: np.dtype):
        self.row, self.dtype, self.total = row, dtype, 0
        self.ds, self.filled, self.parts = None, 0, []


class _Plan(NamedTuple):
    """The first pass over a run's segments: the ``paths`` read (from trial 0 while they follow on
    from each other); for each, its ``trials`` count, its ``logs``' counts (``{log: entries}`` of
    :data:`~.schema.FIELD_LOGS`: births, changes fired; one dict for segments alike) and the set of
    its ``names`` (the same set object for segments alike: the plan grows by a few words a segment);
    the ``columns`` (``{key: _Column}``: per-trial arrays and the logs' fields); the run's trials and
    steps."""

    paths: list
    trials: list
    logs: list
    names: list
    columns: dict
    done: int
    steps: int


def _segments(partial: Path, folder: Path) -> _Plan:
    """:class:`_Plan` of a run's segments, from their member names, ``_segment`` and the logs' headers
    (and an array's header the first time its name is met)."""
    plan = _Plan([], [], [], [], {}, 0, 0)
    columns = plan.columns
    logged: set[str] = set()
    alike: dict[frozenset[str], frozenset[str]] = {}  # one set object for segments alike
    counted: dict[tuple, dict[str, int]] = {}  # one dict of log counts for segments alike
    done = steps = 0
    for first, path in segment_files(folder):
        if first != done:
            break
        headers = _headers(partial, path, lambda name: name in FIELD_LOGS or name not in columns)
        headers.pop("_segment", None)
        headers.pop(ORIGIN, None)  # the run it belongs to: checked by .folder before the readers assemble
        start, done, steps = _segment_range(partial, path)
        named: list[str] = []
        counts = dict.fromkeys(FIELD_LOGS, 0)
        for group in FIELD_LOGS:
            log = headers.pop(group, None)
            if log is None:
                continue
            shape, dtype = log
            if not shape:
                raise _misfit(partial, folder, group, [shape])
            counts[group] = shape[0]
            for field in _log_fields(partial, path, dtype, group):
                key = f"{group}/{field}"
                named.append(key)
                if key not in columns:
                    columns[key] = _Column(shape[1:] + dtype[field].shape, dtype[field].base)
        for key, header in headers.items():
            group, _, name = key.partition("/")
            if group in LOGGED_GROUPS:
                if key in logged:
                    raise HistoryError(f"{where_in(partial, path)}: {key!r} is in two segments of the run")
                logged.add(key)
                continue
            if group not in ("trials", "trial_arrays", *FIELD_LOGS) or not name:
                raise HistoryError(f"{where_in(partial, folder)}: the segments hold an unknown array {key!r}")
            if group == "trial_arrays" and name in COORDINATES:
                raise HistoryError(f"{where_in(partial, folder)}: a per-trial array is named {name!r}, the "
                                   "name of a dimension scale")
            if key not in columns:
                shape, dtype = cast("tuple[tuple, np.dtype]", header)  # (wanted: a name not met before)
                if not shape:
                    raise _misfit(partial, folder, key, [shape])
                columns[key] = _Column(shape[1:], dtype)
            named.append(key)
        names = frozenset(named)
        for key in names:
            group = key.partition("/")[0]
            columns[key].total += counts[group] if group in counts else done - start
        plan.paths.append(path)
        plan.trials.append(done - start)
        plan.logs.append(counted.setdefault(tuple(counts.values()), counts))
        plan.names.append(alike.setdefault(names, names))
    return plan._replace(done=done, steps=steps)


def _flush(columns: dict) -> None:
    """Write the parts buffered for each column, each as one block."""
    for c in columns.values():
        if c.parts:
            block = c.parts[0] if len(c.parts) == 1 else np.concatenate(c.parts)
            c.ds[c.filled : c.filled + len(block)] = block
            c.filled += len(block)
            c.parts = []


def _pack_segments(partial: Path, folder: Path, g: h5py.Group, compress: bool) -> tuple[int, int]:
    """The run's rows into ``g``, a segment at a time: ``(trials, steps)``."""
    plan = _segments(partial, folder)
    columns = plan.columns
    g.create_group("trials")
    for key, c in columns.items():
        group, _, name = key.partition("/")
        c.ds = _create(g.require_group(group), name, (c.total, *c.row), c.dtype, compress)
    buffered = 0
    for i, path in enumerate(plan.paths):
        arrays = _arrays(partial, path)
        arrays.pop("_segment", None)
        arrays.pop(ORIGIN, None)
        for log_name in FIELD_LOGS:
            log = arrays.pop(log_name, None)
            if log is not None:
                arrays.update({f"{log_name}/{field}": log[field]
                               for field in _log_fields(partial, path, log.dtype, log_name)})
        for key, value in arrays.items():
            group, _, name = key.partition("/")
            if group in LOGGED_GROUPS:
                _put(g.require_group(group), name, value, compress)
                continue
            c = columns.get(key) if key in plan.names[i] else None
            rows = plan.logs[i][group] if group in FIELD_LOGS else plan.trials[i]
            if c is None or value.ndim == 0 or value.shape != (rows, *c.row) or value.dtype != c.dtype:
                raise _misfit(partial, folder, key, [value.shape, (rows, *c.row) if c else ()])
            c.parts.append(value)
            buffered += value.nbytes
        del arrays, log
        if buffered > ROWS_BUFFER:
            _flush(columns)
            buffered = 0
    _flush(columns)
    for key, c in columns.items():
        if c.filled != len(c.ds):  # a file changed between the passes
            raise _misfit(partial, folder, key, [(c.filled, *c.row), c.ds.shape])
        _seal(c.ds, compress)
    return plan.done, plan.steps


def _guessed_chunks(shape: tuple, dtype: np.dtype) -> tuple:
    """The chunks HDF5 (h5py's ``chunks=True``) gives a dataset of ``shape`` and ``dtype``."""
    with h5py.File(f"chunks-{os.getpid()}-{next(_memory)}", "w", driver="core", backing_store=False) as probe:
        return probe.create_dataset("x", shape=shape, dtype=dtype, chunks=True).chunks


def _pack_snapshots(partial: Path, folder: Path, g: h5py.Group, done: int, compress: bool) -> None:
    """The run's snapshots (those of trials up to ``done``) stacked into ``g/snapshots``, read a file at a time.

    The arrays are those of the first snapshot file (each later one must hold them, alike in shape
    and dtype).  A compressed array is chunked as ``chunks=True`` would chunk it, but no deeper than
    as many snapshots as fit in :data:`SNAPSHOT_BUFFER` (but ``trial`` and ``step``, 1-D, whose chunks
    h5py keeps under 1 MiB), and buffered a chunk deep, so that each write covers whole chunks: the
    memory used is bounded, however many snapshots there are."""
    paths = [path for trial, path in snapshot_files(folder) if trial <= done]
    if not paths:
        return
    plan = cast(dict[str, tuple[tuple, np.dtype]], _headers(partial, paths[0], lambda name: True))  # every header
    snapshot_bytes = sum(math.prod(shape) * dtype.itemsize for shape, dtype in plan.values())
    block = max(1, SNAPSHOT_BUFFER // max(1, snapshot_bytes))
    snapshots = g.create_group("snapshots")
    datasets, buffers = {}, {}
    chunks: tuple | bool
    for key, (row, dtype) in plan.items():
        group, _, name = key.rpartition("/")
        parent = snapshots.require_group(group) if group else snapshots
        shape, depth, chunks = (len(paths), *row), 1, True
        if _filtered(shape, dtype, compress):
            chunks = _guessed_chunks(shape, dtype)
            if row:  # a 1-D array (trial, step) keeps its chunks (h5py keeps them under 1 MiB)
                chunks = (min(chunks[0], block), *chunks[1:])
            depth = chunks[0]
        datasets[key] = _create(parent, name, shape, dtype, compress, chunks)
        buffers[key] = np.empty((depth, *row), dtype=dtype)
    for i, path in enumerate(paths):
        arrays = _arrays(partial, path)
        for key, ds in datasets.items():
            value, (row, dtype) = arrays.get(key), plan[key]
            if value is None:
                raise HistoryError(f"{where_in(partial, folder)}: a snapshot file lacks the {key!r} array")
            if value.shape != row or value.dtype != dtype:
                raise _misfit(partial, folder, key, [row, value.shape])
            buffer = buffers[key]
            j = i % len(buffer)
            buffer[j] = value
            if j == len(buffer) - 1 or i == len(paths) - 1:
                ds[i - j : i + 1] = buffer[: j + 1]
        del arrays
    for ds in datasets.values():
        _seal(ds, compress)


def _assemble_run(partial: Path, folder: Path, g: h5py.Group, compress: bool) -> None:
    g.attrs.update(_attributes(partial, folder / RUN_FILE) if (folder / RUN_FILE).is_file() else {})
    done, steps = _pack_segments(partial, folder, g, compress)
    _pack_snapshots(partial, folder, g, done, compress)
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
    for index in started_runs(partial):
        _assemble_run(partial, run_folder(partial, index), runs.create_group(str(index)), compress)
    _complete_metadata(partial, dst)
    _describe(dst)


def _complete_metadata(partial: Path, dst: h5py.File) -> None:
    """The root's ``metadata`` with the runs' start and end times (:func:`.metadata.completed`);
    a history without it (written before it was recorded) is left as it is."""
    text = dst.attrs.get(metadata.ATTRIBUTE)
    if text is None:
        return
    where = f"{partial}: {ROOT_FILE} attribute {metadata.ATTRIBUTE}"
    meta = metadata.parse(text.decode("utf-8") if isinstance(text, bytes) else str(text), where)
    planned = dst.attrs.get("runs_planned", 0)
    runs = [dict(g.attrs) for g in dst["runs"].values()]
    dst.attrs[metadata.ATTRIBUTE] = json.dumps(metadata.completed(meta, runs, int(planned)))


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
    with replacing(out) as tmp, h5py.File(tmp, "w") as f:
        assemble(partial, f, compress=True)
    return out


def __getattr__(name: str):
    if name == "run_indices":  # its old name, which reader.run_indices (the runs a history holds) also has
        warnings.warn("ncs_des.history.assemble.run_indices is now started_runs", DeprecationWarning, stacklevel=2)
        return started_runs
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
