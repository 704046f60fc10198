"""What a history must look like, and reading it without a traceback.

Every access to the file goes through one guard (``_reading``, used by
:func:`member`, :func:`members`, :func:`attribute` and :func:`read_dataset`)
that turns the HDF5 library's errors into one :class:`~ncs_des.errors.HistoryError`
line naming the file and the object; :func:`check_history` checks the
layout and the types the readers rely on (the kinds of the objects, the
dtypes and dimensions of the datasets, the attributes, the JSON) and the
structure (lengths against ``trials_done``, runs against ``runs_planned``:
:func:`check_rows`), so that a
damaged history is refused when it is opened, whatever is read from it.
Data is read only through :func:`read_dataset`, which reports a chunk that
fails its checksum the same way.
"""

from __future__ import annotations

import json
from contextlib import contextmanager

import h5py
import numpy as np

from ..errors import HistoryError
from . import checksum
from . import metadata as run_metadata
from .assemble import H5_ERRORS, json_object, library_message, source_name
from .schema import CHANGES_FIRED, COORDINATES, FIRED_DTYPE, LOGGED, TRIAL_DTYPES

#: attributes the readers use, with the type each must have (others are not read)
ROOT_ATTRIBUTES = {
    "format": str, "format_version": int, "runs_planned": int, "world_kind": str, "tick_seconds": float,
    "actions_last": bool, "plugins": dict, "scenario_path": str, "optimal_steps": float, "optimal_time": float,
}  # fmt: skip
RUN_ATTRIBUTES = {
    "run_index": int, "trials_done": int, "steps_total": int, "complete": bool, "wall_seconds": float,
    "sim_time": int, "sim_seconds": float, "optimal_steps": float, "optimal_time": float, "started": str,
    "finished": str,
}  # fmt: skip
#: snapshot arrays with one entry per snapshot; the others are (snapshots, rules, ...)
SNAPSHOT_COUNTERS = ("trial", "step")
_EXPECTED = {int: "a whole number", float: "a number", bool: "true or false", str: "text", dict: "a JSON object"}
_KINDS = {h5py.Group: "a group", h5py.Dataset: "a dataset"}


def as_text(value) -> str:
    """Attributes and scalar string datasets come back as bytes or str; make them str."""
    return value.decode("utf-8") if isinstance(value, bytes) else str(value)


# ------------------------------------------------- the reads of the file
def _damage(exc: BaseException, obj) -> str:
    """What a read error of ``obj`` says: a chunk whose filters fail (with
    Fletcher-32: its checksum), or the library's message."""
    if isinstance(obj, h5py.Dataset) and "filter returned failure" in str(exc):
        return f"data {'fails its checksum' if obj.fletcher32 else 'cannot be decompressed'} (the file is damaged)"
    return f"cannot be read, the file is damaged ({library_message(exc)})"


@contextmanager
def _reading(obj, what: str | None = None):
    """Turn an error of the HDF5 library while reading ``obj`` (or ``what``
    of it: an attribute, a member) into one HistoryError line."""
    try:
        yield
    except H5_ERRORS as exc:
        raise HistoryError(f"{source_name(obj.file)}: {what or object_path(obj)}: {_damage(exc, obj)}") from None


def _a(kind) -> str:
    """'a group', 'a dataset' (``kind``: an object, a class or a tuple of classes)."""
    if isinstance(kind, tuple):
        return " or ".join(map(_a, kind))
    for cls, text in _KINDS.items():
        if kind is cls or isinstance(kind, cls):
            return text
    return "a named datatype"


def object_path(obj) -> str:
    """``obj``'s path in the file ('?' if a damaged file cannot tell)."""
    try:
        return obj.name or "?"
    except H5_ERRORS:
        return "?"


def _join(group: h5py.Group, name: str) -> str:
    return f"{object_path(group).rstrip('/')}/{name}"


def members(group: h5py.Group) -> list[str]:
    """The names in ``group`` (HDF5's order: sorted by name)."""
    with _reading(group):
        names = list(group)
    if not all(isinstance(name, str) for name in names):  # h5py gives bytes for a name that is not UTF-8
        raise HistoryError(f"{source_name(group.file)}: {object_path(group)} holds a name that is not "
                           "UTF-8 (the file is damaged)")
    return names


def member(group: h5py.Group, name: str, kind, listed: bool = False):
    """``group[name]`` if it is a ``kind`` (``h5py.Group``, ``h5py.Dataset``
    or a tuple of them), None if there is no ``name`` (``listed``: a name
    :func:`members` gave, which must be there); a :class:`HistoryError` if
    it is of another kind (``out.h5: /runs/0 is a dataset, expected a
    group``) or cannot be opened.  Only the history's own objects are
    opened: an external link, or a dataset whose data is stored in other
    files (external storage, a virtual dataset), is a :class:`HistoryError`
    before anything outside the file is opened."""
    path = _join(group, name)
    with _reading(group, path):
        link = group.get(name, getlink=True)  # the link itself: an external one is not followed
        if link is None:
            if listed:
                raise HistoryError(f"{source_name(group.file)}: {path} is listed but cannot be "
                                   "opened (the file is damaged)")
            return None
        if isinstance(link, h5py.ExternalLink):
            raise HistoryError(f"{source_name(group.file)}: {path} is a link to another file ({link.filename!r}), "
                               "expected an object of the history (a reader opens only "
                               "the history's own objects)")  # fmt: skip
        obj = group[name]
        outside = isinstance(obj, h5py.Dataset) and (obj.is_virtual or obj.external is not None)
    if outside:
        raise HistoryError(f"{source_name(group.file)}: {path} holds data stored in other files, expected data "
                           f"of the history (a reader opens only the history's own objects)")  # fmt: skip
    if not isinstance(obj, kind):
        raise HistoryError(f"{source_name(group.file)}: {path} is {_a(obj)}, expected {_a(kind)}")
    return obj


def read_dataset(ds: h5py.Dataset) -> np.ndarray:
    """All of ``ds`` (``ds[()]``).  Every reader reads data through this: a
    read error of the HDF5 library (a chunk that fails its checksum, a
    damaged file) is a :class:`HistoryError` naming the file and the dataset."""
    with _reading(ds):
        return checksum.checked(ds, ds[()], source_name(ds.file))


def _holds(dtype: np.dtype) -> str:
    if h5py.check_string_dtype(dtype) is not None:
        return "strings"
    return "compound values" if dtype.names else f"values of type {dtype}"


def numbers(ds: h5py.Dataset, ndim: int, at_least: bool = False) -> h5py.Dataset:
    """``ds``, after checking that it holds numbers in ``ndim`` dimensions
    (or more, ``at_least``); else a :class:`HistoryError`."""
    with _reading(ds):
        dtype, shape = ds.dtype, ds.shape
    if dtype.kind not in "biuf":
        raise HistoryError(f"{source_name(ds.file)}: {object_path(ds)} holds {_holds(dtype)}, expected numbers")
    if len(shape) < ndim or (len(shape) > ndim and not at_least):
        expected = f"{ndim}-D{' or more' if at_least else ''}"
        raise HistoryError(f"{source_name(ds.file)}: {object_path(ds)} is {len(shape)}-D, expected {expected}")
    return ds


def text_dataset(f: h5py.File, name: str) -> str | None:
    """Root dataset ``name`` (``scenario``, ``scenario_resolved``) as text, None if absent;
    a :class:`HistoryError` if it is not one string."""
    ds = member(f, name, h5py.Dataset)
    if ds is None:
        return None
    with _reading(ds):
        dtype, shape = ds.dtype, ds.shape
    if h5py.check_string_dtype(dtype) is None:
        raise HistoryError(f"{source_name(f)}: {object_path(ds)} holds {_holds(dtype)}, expected one string")
    if shape != ():
        raise HistoryError(f"{source_name(f)}: {object_path(ds)} is an array of shape {shape}, expected one string")
    value = read_dataset(ds)
    try:
        return as_text(value)
    except UnicodeDecodeError:
        raise HistoryError(f"{source_name(f)}: {object_path(ds)} is not valid UTF-8 text") from None


def _shown(value) -> str:
    """A bad attribute value, briefly, on one line."""
    if np.ndim(value):
        return f"an array of shape {np.shape(value)}"
    text = value.decode("utf-8", "replace") if isinstance(value, bytes) else str(value)
    return repr(text if len(text) <= 40 else text[:37] + "...")


def _convert(value, kind):
    """``value`` as a ``kind`` (see :func:`attribute`), or None if it is not one."""
    if kind in (str, dict):
        try:
            return as_text(value) if isinstance(value, (str, bytes)) else None
        except UnicodeDecodeError:
            return None
    v = np.asarray(value)
    if v.ndim or v.dtype.kind not in "biuf":
        return None
    if kind is float:
        return float(v)
    if not np.isfinite(v) or v != np.round(v) or (kind is bool and v not in (0, 1)):
        return None
    return kind(v)


def attribute(obj, name: str, kind=float, default=None):
    """Attribute ``name`` of the root or of a run's group as a ``kind``:
    ``int`` (a whole number), ``float``, ``bool`` (true, false, 1 or 0),
    ``str``, or ``dict`` (text holding a JSON object); ``default`` if it is
    absent.  Any other value is a :class:`HistoryError`, e.g. ``out.h5: root
    attribute format_version is 'abc', expected a whole number`` or ``out.h5:
    root attribute plugins is not valid JSON (...)``."""
    where = f"root attribute {name}" if object_path(obj) == "/" else f"{object_path(obj)} attribute {name}"
    with _reading(obj, where):
        if name not in obj.attrs:
            return default
        value = obj.attrs[name]
    converted = _convert(value, kind)
    if converted is None:
        raise HistoryError(f"{source_name(obj.file)}: {where} is {_shown(value)}, expected {_EXPECTED[kind]}")
    return json_object(converted, f"{source_name(obj.file)}: {where}") if kind is dict else converted


# ------------------------------------------------------------ the layout
def trial_datasets(g: h5py.Group) -> dict[str, h5py.Dataset]:
    """A run's ``trials/`` datasets by name, each checked to hold numbers, 1-D."""
    t = member(g, "trials", h5py.Group)
    return {} if t is None else {k: numbers(member(t, k, h5py.Dataset, listed=True), 1) for k in members(t)}


def trial_arrays(g: h5py.Group) -> dict[str, h5py.Dataset]:
    """A run's ``trial_arrays/`` datasets by name: numbers, ``(trials, ...)``; ``hidden_counts`` 2-D
    (its dimension scales, :data:`~.schema.COORDINATES`, are not among them)."""
    a = member(g, "trial_arrays", h5py.Group)
    if a is None:
        return {}
    names = [k for k in members(a) if k not in COORDINATES]
    return {k: numbers(member(a, k, h5py.Dataset, listed=True), 2, at_least=k != "hidden_counts") for k in names}


def _collect(group: h5py.Group, prefix: str, out: dict) -> None:
    for k in members(group):
        obj = member(group, k, (h5py.Group, h5py.Dataset), listed=True)
        if isinstance(obj, h5py.Group):
            _collect(obj, f"{prefix}{k}/", out)
        else:
            out[prefix + k] = obj


def snapshot_datasets(g: h5py.Group) -> dict[str, h5py.Dataset]:
    """A run's snapshot arrays by path under ``snapshots/`` (``fitness``, ``genes/w_hidden``), checked:
    numbers; ``trial`` and ``step`` 1-D; the others (snapshots, rules, ...) with the
    snapshots of ``trial`` and the rules of ``fitness``; ``step`` and ``fitness`` present
    when there are snapshots."""
    s = member(g, "snapshots", h5py.Group)
    found: dict[str, h5py.Dataset] = {}
    if s is not None:
        _collect(s, "", found)
    if not found:
        return found
    name = source_name(g.file)
    if "trial" not in found:
        raise HistoryError(f"{name}: {object_path(s)} has no 'trial' array")
    count = numbers(found["trial"], 1).shape[0]
    missing = [k for k in ("step", "fitness") if k not in found] if count else []
    if missing:
        raise HistoryError(f"{name}: {object_path(s)} has no {missing[0]!r} array")
    fitness = found.get("fitness")
    rules = numbers(fitness, 2, at_least=True).shape[1] if fitness is not None else None
    for key, ds in found.items():
        counter = key in SNAPSHOT_COUNTERS
        shape = numbers(ds, 1 if counter else 2, at_least=not counter).shape
        if shape[0] != count or not (counter or rules is None or shape[1] == rules):
            others = [found["trial"]] + ([fitness] if fitness is not None else [])
            against = ", ".join(f"{object_path(o)} {o.shape}" for o in others)
            raise HistoryError(f"{name}: the snapshot arrays disagree: {object_path(ds)} has shape {shape}, {against}")
    return found


def fired_datasets(g: h5py.Group) -> dict[str, h5py.Dataset]:
    """A run's ``changes_fired/`` datasets by field (``index``, ``trial``, ``time``), ``{}`` when it has
    none (no change fired, or a history from before the record); checked: all three, 1-D numbers of
    one length, ``index`` and ``trial`` whole numbers."""
    c = member(g, CHANGES_FIRED, h5py.Group)
    if c is None:
        return {}
    found = {}
    for field in FIRED_DTYPE.names or ():
        ds = member(c, field, h5py.Dataset)
        if ds is None:
            raise HistoryError(f"{source_name(g.file)}: {object_path(c)} has no {field!r} array")
        numbers(ds, 1)
        if field != "time" and ds.dtype.kind not in "iu":
            raise HistoryError(f"{source_name(g.file)}: {object_path(ds)} holds values of type {ds.dtype}, "
                               "expected whole numbers")
        found[field] = ds
    lengths = {ds.shape[0] for ds in found.values()}
    if len(lengths) > 1:
        shown = ", ".join(f"{object_path(ds)} {ds.shape}" for ds in found.values())
        raise HistoryError(f"{source_name(g.file)}: the changes_fired arrays disagree: {shown}")
    return found


def resolved_json(f: h5py.File) -> dict | None:
    """``/scenario_resolved`` parsed, None if absent; checked where the readers use it:
    its sections are objects, ``changes`` a list of them each with a whole-number ``at_trial``
    or a number ``at_time``."""
    text = text_dataset(f, "scenario_resolved")
    if text is None:
        return None
    where = f"{source_name(f)}: /scenario_resolved"
    resolved = json_object(text, where)
    for key in ("world", "learner", "run", "record", "params"):
        if not isinstance(resolved.get(key, {}), dict):
            raise HistoryError(f"{where}: {key} is not an object")
    if not isinstance(resolved.get("learner", {}).get("plugins", {}), dict):
        raise HistoryError(f"{where}: learner.plugins is not an object")
    changes = resolved.get("changes", [])
    if not isinstance(changes, list) or not all(isinstance(c, dict) for c in changes):
        raise HistoryError(f"{where}: changes is not a list of objects")
    for i, c in enumerate(changes):
        if "at_time" in c and "at_trial" not in c:
            at = c["at_time"]
            if not isinstance(at, (int, float)) or isinstance(at, bool):
                raise HistoryError(f"{where}: changes[{i}].at_time is {json.dumps(at)[:40]}, expected a number")
            continue
        at = c.get("at_trial")
        if not isinstance(at, int) or isinstance(at, bool):
            raise HistoryError(f"{where}: changes[{i}].at_trial is {json.dumps(at)[:40]}, expected a whole number")
    return resolved


def root_metadata(f: h5py.File) -> dict | None:
    """The root attribute ``metadata`` parsed and checked (:func:`.metadata.parse`), None if absent."""
    text = attribute(f, run_metadata.ATTRIBUTE, str)
    if text is None:
        return None
    return run_metadata.parse(text, f"{source_name(f)}: root attribute {run_metadata.ATTRIBUTE}")


def check_history(f: h5py.File) -> None:
    """Check what the readers rely on, so that a damaged history is refused
    in one line when it is opened (:class:`HistoryError`): the root and run
    attributes of :data:`ROOT_ATTRIBUTES` / :data:`RUN_ATTRIBUTES` have their
    types, and ``metadata`` its keys' (:func:`root_metadata`); ``/scenario`` and
    ``/scenario_resolved`` are one string each, the latter a JSON object; ``runs``, ``runs/<i>``, ``trials``,
    ``trial_arrays``, ``snapshots``, ``trajectories`` and ``action_logs`` are groups; the
    per-trial datasets hold numbers, 1-D (``trial_arrays``: 2-D or more);
    the snapshot arrays agree in their snapshots and rules, the
    ``changes_fired`` arrays in length (:func:`fired_datasets`).  And the
    structure: no run beyond ``runs_planned``, each run's rows as
    :func:`check_rows` says, the same per-trial names in every run with rows.  Data is not read (but
    the scenario's, and each run's ``trial`` and ``steps``): a damaged chunk
    elsewhere is found by :func:`read_dataset`."""
    for key, kind in ROOT_ATTRIBUTES.items():
        attribute(f, key, kind)
    root_metadata(f)
    text_dataset(f, "scenario")
    planned = attribute(f, "runs_planned", int)
    resolved = resolved_json(f)
    trials = resolved.get("run", {}).get("trials") if resolved is not None else None
    if attribute(f, "format_version", int, 1) < 2:  # format 1: its complete flag is not checked against run.trials
        trials = None
    names = {}  # the per-trial names of the runs with rows, by run
    for index, g in run_groups(f):
        if planned is not None and index >= planned:
            raise HistoryError(f"{source_name(f)}: /runs/{index} is a run beyond the {planned} the history was "
                               f"written with (runs 0..{planned - 1})")  # fmt: skip
        attrs = {key: attribute(g, key, kind) for key, kind in RUN_ATTRIBUTES.items()}
        data = trial_datasets(g)
        check_rows(g, index, attrs, data, trial_arrays(g), trials if isinstance(trials, int) else None)
        if data:
            names[index] = set(data)
        snapshot_datasets(g)
        fired_datasets(g)
        for group in LOGGED.values():
            member(g, group, h5py.Group)
    _same_names(f, names)


def _same_names(f: h5py.File, names: dict[int, set]) -> None:
    """Every run with rows has the same per-trial names (``names``: by run)."""
    if not names:
        return
    first, expected = next(iter(names.items()))
    for index, found in names.items():
        if found != expected:
            lacking, other = (index, first) if expected - found else (first, index)
            missing = sorted(names[other] - names[lacking])[0]
            raise HistoryError(f"{source_name(f)}: /runs/{lacking}/trials has no {missing!r}, which "
                               f"/runs/{other}/trials holds (the file is damaged)")  # fmt: skip


def check_rows(g: h5py.Group, index: int, attrs: dict, data: dict, arrays: dict, trials: int | None) -> None:
    """One run's rows against its attributes ``attrs`` (:data:`RUN_ATTRIBUTES` as :func:`attribute`
    gives them; :class:`HistoryError` if not): ``run_index`` is
    its group's; with ``trials_done`` n > 0, ``trials/trial`` and ``trials/steps`` are there;
    every per-trial dataset has n entries (``trial_arrays``: n rows), whole numbers where
    :data:`~.schema.TRIAL_DTYPES` says so; ``trial`` is 0 .. n-1; ``steps`` are >= 0 and sum to
    ``steps_total``; a ``complete`` run did its ``trials`` (the scenario's ``run.trials``; None: not checked,
    as in a format 1 history).
    Reads ``trial`` and ``steps`` only."""
    name, where = source_name(g.file), object_path(g)
    own = attrs["run_index"]
    if own is not None and own != index:
        raise HistoryError(f"{name}: {where} holds run {own} (attribute run_index), not run {index} "
                           "(copied from another run?)")
    done = attrs["trials_done"]
    if done is None:
        done = len(data["trial"]) if "trial" in data else 0
    if done < 0:
        raise HistoryError(f"{name}: {where} attribute trials_done is {done}, expected a count")
    if done > 0:
        for required in ("trial", "steps"):
            if required not in data:
                raise HistoryError(f"{name}: {where} did {done} trials but has no "
                                   f"trials/{required} (the file is damaged)")
    for key, ds in {**data, **arrays}.items():
        length = ds.shape[0]
        if length != done:
            raise HistoryError(f"{name}: {object_path(ds)} has {length} entries, expected one per trial: "
                               f"{done} (attribute trials_done)")  # fmt: skip
        wanted = TRIAL_DTYPES.get(key)
        if wanted is not None and np.dtype(wanted).kind in "iu" and ds.dtype.kind not in "biu":
            raise HistoryError(f"{name}: {object_path(ds)} holds values of type {ds.dtype}, expected whole numbers")
    if done > 0:
        trial = read_dataset(data["trial"])
        if not np.array_equal(trial, np.arange(done)):
            bad = int(np.flatnonzero(trial != np.arange(done))[0])
            raise HistoryError(f"{name}: {object_path(data['trial'])}[{bad}] is {trial[bad]}, expected "
                               f"{bad} (trials count from 0)")
        steps = read_dataset(data["steps"])
        if steps.min() < 0:
            bad = int(np.argmin(steps))
            raise HistoryError(f"{name}: {object_path(data['steps'])}[{bad}] is {steps[bad]}, expected a count >= 0")
        total = attrs["steps_total"]
        if total is not None and int(steps.sum()) != total:
            raise HistoryError(f"{name}: {object_path(data['steps'])} sums to {int(steps.sum())}, but the run's "
                               f"steps_total is {total} (the file is damaged)")  # fmt: skip
    if attrs["complete"] and trials is not None and done != trials:
        raise HistoryError(f"{name}: {where} is marked complete after {done} of its {trials} "
                           "trials (the history is damaged)")


def run_groups(f: h5py.File) -> list[tuple[int, h5py.Group]]:
    """(index, group) of every run, in numeric order (``10`` after ``9``, not after ``1``)."""
    runs = member(f, "runs", h5py.Group)
    if runs is None:
        return []
    found = [(int(k), member(runs, k, h5py.Group, listed=True)) for k in members(runs) if k.isdigit()]
    return sorted(found, key=lambda item: item[0])
