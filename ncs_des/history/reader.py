"""Read a history (``OUT.h5``, or the ``OUT.h5.partial`` folder) back as numpy arrays.

The layout is :mod:`.schema`'s: root attributes (``format =
"ncs-des-history"``, the world's kind and tick, the plugins that served the
run), ``/scenario`` (TOML text), ``/scenario_resolved`` (JSON), and one group
per run under ``/runs/<i>`` with per-trial 1-D datasets in ``trials/`` and
optional population snapshots in ``snapshots/``.  Runs may have different
lengths (a killed run stops early), so per-trial data comes back NaN-padded
to the longest run.  Files of a ``format_version`` this reader does not know
are refused.

Every function takes the path of the history (or an already open
:class:`h5py.File`, which is then left open).  Problems with the file are
:class:`~ncs_des.errors.HistoryError` with one line naming the file and what
is wrong, e.g.::

    out/woods1.h5: no per-trial dataset 'stpes' (available: covers, ..., steps)
    out/woods1.h5: /runs/0 is a dataset, expected a group
    out/woods1.h5: /runs/0/trials/steps holds strings, expected numbers
    out/woods1.h5: root attribute format_version is 'abc', expected a whole number
    out/woods1.h5: /runs/0/trials/steps: data fails its checksum (the file is damaged)

:func:`open_history` checks the layout and the types the readers rely on
(:func:`~.layout.check_history`), so a damaged history is refused when it
is opened, whatever is read from it; data is read through
:func:`~.layout.read_dataset`, which reports a chunk that fails its checksum.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import h5py
import numpy as np

from ..errors import HistoryError
from ..kernel.outcomes import CAUSE_CODES
from ..kernel.trial import ACTION_LOG_COLUMNS
from . import metadata as run_metadata
from .assemble import H5_ERRORS, in_memory, is_partial, library_message, source_name
from .folder import check_folder
from .guarded import (
    as_text,  # noqa: F401 - part of the reader's API, as before
    attribute,
    check_history,
    fired_datasets,
    member,
    members,
    numbers,
    object_path,
    read_dataset,
    resolved_json,
    root_metadata,
    run_groups,
    snapshot_datasets,
    text_dataset,
    trial_arrays,
    trial_datasets,
)
from .schema import BIRTHS, FORMAT, FORMAT_VERSION, READABLE_VERSIONS, partial_path


# ------------------------------------------------------- opening, runs
def open_history(path) -> h5py.File:
    """Open a history read-only, after checking it is one (so callers get a clear error).

    ``path`` is a history file (``OUT.h5``) or the folder of a history still
    being written, or left by a killed run (``OUT.h5.partial``), which is read
    as one file in memory.  Its layout is checked (:func:`check_history`).
    """
    p = Path(path)
    if is_partial(p):
        check_folder(p)  # its own regular files only, segments that follow on and are the run's own
        f = in_memory(p)
    else:
        if not p.is_file():
            hint = f" (a partial history is at {partial_path(p)})" if is_partial(partial_path(p)) else ""
            raise HistoryError(f"{p}: no such history file{hint}")
        if not h5py.is_hdf5(p):
            raise HistoryError(f"{p}: not an HDF5 file")
        try:
            f = h5py.File(p, "r")
        except H5_ERRORS as exc:
            raise HistoryError(f"{p}: cannot read HDF5 file ({library_message(exc)})") from None
    try:
        if attribute(f, "format", str) != FORMAT:
            raise HistoryError(f"{p}: not an ncs-des history (root attribute 'format' is not {FORMAT!r})")
        version = attribute(f, "format_version", int, 1)
        if version not in READABLE_VERSIONS:
            raise HistoryError(
                f"{p}: history format_version {version} is not one this reader knows "
                f"({', '.join(map(str, READABLE_VERSIONS))}; this is ncs-des writing version {FORMAT_VERSION})"
            )
        check_history(f)
        if not is_partial(p) and version >= 2:  # packed only once every run was complete
            planned, found = attribute(f, "runs_planned", int, 0), len(run_groups(f))
            if found < planned:  # (check_history refused a run beyond them: one is missing)
                raise HistoryError(f"{p}: holds {found} of the {planned} runs it was written "
                                   "with (the file is damaged)")
    except BaseException:
        f.close()
        raise
    return f


def name_of(path) -> str:
    """How errors name a history: its path, or the path an open one was read from."""
    return source_name(path) if isinstance(path, h5py.File) else str(path)


@contextmanager
def opened(path) -> Iterator[h5py.File]:
    """Yield an open history (a path, or an open :class:`h5py.File` which is
    left open); close it afterwards only if it was opened here."""
    if isinstance(path, h5py.File):
        yield path
        return
    f = open_history(path)
    try:
        yield f
    finally:
        f.close()


def run_group(f: h5py.File, run: int) -> h5py.Group:
    for i, g in run_groups(f):
        if i == int(run):
            return g
    known = [i for i, _ in run_groups(f)]
    raise HistoryError(f"{source_name(f)}: no run {run} (runs: {known})")


def run_indices(path) -> list[int]:
    """Indices of the runs in the file, sorted numerically (group names are strings)."""
    with opened(path) as f:
        return [i for i, _ in run_groups(f)]


def _names_in(f: h5py.File) -> list[str]:
    return sorted({name for _, g in run_groups(f) for name in trial_datasets(g)})


def trial_names(path) -> list[str]:
    """Names of the per-trial datasets present in any run, sorted (what ``trials`` accepts)."""
    with opened(path) as f:
        return _names_in(f)


def series(g: h5py.Group, name: str) -> np.ndarray:
    """One run's per-trial dataset as float64 (empty if the run lacks it)."""
    t = member(g, "trials", h5py.Group)
    ds = None if t is None else member(t, name, h5py.Dataset)
    return np.empty(0) if ds is None else np.asarray(read_dataset(numbers(ds, 1)), dtype=np.float64)


def trials(path, name: str, runs=None) -> np.ndarray:
    """Per-trial dataset ``name`` for ``runs`` (default all) as (n_runs, n_trials_max) float64.

    Runs shorter than the longest are padded with NaN, so a killed run does not
    shift or truncate the others.  A history with no rows yet (a partial one
    killed before its first flush) gives ``(n_runs, 0)``.
    """
    with opened(path) as f:
        available = _names_in(f)
        if available and name not in available:  # (none available: killed before its first flush, no rows yet)
            raise HistoryError(f"{source_name(f)}: no per-trial dataset {name!r} (available: {', '.join(available)})")
        wanted = run_indices(f) if runs is None else [int(r) for r in runs]
        rows = [series(run_group(f, r), name) for r in wanted]
    width = max((len(r) for r in rows), default=0)
    out = np.full((len(rows), width), np.nan)
    for i, row in enumerate(rows):
        out[i, : len(row)] = row
    return out


def hidden_distribution(path, runs=None) -> np.ndarray:
    """Rules with ``h`` connected hidden nodes after each trial: ``(n_runs,
    n_trials_max, hidden_max + 1)`` float64, NaN-padded like :func:`trials`."""
    with opened(path) as f:
        wanted = run_indices(f) if runs is None else [int(r) for r in runs]
        rows = []
        for r in wanted:
            ds = trial_arrays(run_group(f, r)).get("hidden_counts")
            if ds is None:
                raise HistoryError(f"{source_name(f)}: run {r} has no per-trial dataset 'hidden_counts'")
            rows.append(np.asarray(read_dataset(ds), dtype=np.float64))
    width = max((len(r) for r in rows), default=0)
    depth = max((r.shape[1] for r in rows), default=0)
    out = np.full((len(rows), width, depth), np.nan)
    for i, row in enumerate(rows):
        out[i, : len(row), : row.shape[1]] = row
    return out


def snapshots(path, run: int) -> dict[str, np.ndarray]:
    """Population snapshots of one run, keyed by their path under ``snapshots/``:
    ``trial`` (trials done when it was taken) and ``step`` (decisions made), one
    entry per snapshot; ``fitness``, ``mu``, ``psi``, ``omega``, ``hidden``,
    ``ids``, ``parents`` (``(S, P, 2)``, -1: none) and ``birth`` (the step each
    rule was written), ``(S, P)``; and the representation's genes,
    ``genes/<name>`` (MLP: ``genes/w_hidden``, ``genes/w_out``; RBF:
    ``genes/centres``, ``genes/spreads``, ``genes/w_out``), ``(S, P, ...)``.
    Units and meanings: :data:`~ncs_des.history.names.NAMES` (docs/history.md).

    Empty dict when the run took none, so callers need not special-case it.
    """
    with opened(path) as f:
        found = snapshot_datasets(run_group(f, run))
        if not found or found["trial"].shape[0] == 0:
            return {}
        return {key: read_dataset(ds) for key, ds in found.items()}


def snapshot_index(snaps: dict, snapshot: int, run: int, where) -> int:
    """The position of snapshot ``snapshot`` (negative: from the end) in the
    :func:`snapshots` ``snaps`` of run ``run``; a :class:`HistoryError`
    beginning with ``where`` (the history's name) when there is none."""
    if not snaps:
        raise HistoryError(f"{where}: run {run} has no population snapshots")
    count = len(snaps["trial"])
    if not -count <= int(snapshot) < count:
        raise HistoryError(
            f"{where}: snapshot {snapshot} is out of range: run {run} has {count} "
            f"snapshot{'s' if count != 1 else ''} (indices 0..{count - 1}, or negative from the end)"
        )
    return int(snapshot) % count


def births(path, run: int) -> dict[str, np.ndarray]:
    """The birth log of run ``run`` (``record.births``): one entry per rule
    ever written, in order, a column per field of
    :data:`~ncs_des.learner.births.BIRTH_DTYPE` (``parents`` ``(n, 2)``,
    ``operator`` as text: ``init``, ``cover``, ``ga`` or a plugin's name);
    ``{}`` when the run kept none."""
    with opened(path) as f:
        g = member(run_group(f, run), BIRTHS, h5py.Group)
        if g is None:
            return {}
        out = {name: read_dataset(member(g, name, h5py.Dataset, listed=True)) for name in members(g)}
    if "operator" in out:  # stored as UTF-8 bytes
        out["operator"] = np.char.decode(out["operator"], "utf-8", "replace")
    return out


#: the action log's cause codes as the Cause strings, for indexing by an array of codes
CAUSE_NAMES = np.array([str(c) for c in CAUSE_CODES])


def _logged(f: h5py.File, run: int, group: str, trial: int, what: str, columns: int, expected: str) -> np.ndarray:
    """The ``group/<trial>`` dataset of a run: (n, ``columns``) numbers, else a one-line :class:`HistoryError`."""
    g = member(run_group(f, run), group, h5py.Group)
    ds = None if g is None else member(g, str(int(trial)), h5py.Dataset)
    if ds is None:
        raise HistoryError(f"{source_name(f)}: run {run} has no {what} for trial {trial}")
    shape = numbers(ds, 2).shape
    if shape[1] != columns:
        raise HistoryError(f"{source_name(f)}: {object_path(ds)} has shape {shape}, expected (n, "
                           f"{columns}) rows of {expected}")
    return read_dataset(ds)


def logged_trials(path, run: int, group: str = "trajectories") -> list[int]:
    """Trials of run ``run`` with an entry in ``group`` (``trajectories``, ``action_logs``), sorted."""
    with opened(path) as f:
        g = member(run_group(f, run), group, h5py.Group)
        return sorted(int(k) for k in members(g) if k.isdigit()) if g is not None else []


def trajectory_trials(path, run: int) -> list[int]:
    """Trials of run ``run`` whose robot path was logged (robot arena), sorted."""
    return logged_trials(path, run, "trajectories")


def trajectory(path, run: int, trial: int) -> np.ndarray:
    """The logged path of one trial: ``(n, 4)`` rows of (seconds into the trial, x, y, heading)."""
    with opened(path) as f:
        return _logged(f, run, "trajectories", trial, "trajectory", 4, "(s, x, y, heading)")


def action_log(path, run: int, trial: int) -> dict[str, np.ndarray]:
    """The logged actions of one trial (``record.actions_every``), a column per
    name of :data:`~ncs_des.kernel.trial.ACTION_LOG_COLUMNS`: ``start`` and
    ``duration`` in seconds, ``action`` / ``action_end`` / ``match_size`` /
    ``action_set_size`` whole numbers, ``reward``, and ``cause`` as the
    :class:`~ncs_des.kernel.outcomes.Cause` strings (``"bump"``...)."""
    with opened(path) as f:
        rows = _logged(f, run, "action_logs", trial, "action log", len(ACTION_LOG_COLUMNS),
                       ", ".join(ACTION_LOG_COLUMNS))
        codes = rows[:, ACTION_LOG_COLUMNS.index("cause")].astype(np.int64)
        if codes.size and (codes.min() < 0 or codes.max() >= len(CAUSE_CODES)):
            raise HistoryError(f"{source_name(f)}: run {run} action log of trial {trial} has a cause code outside "
                               f"0..{len(CAUSE_CODES) - 1}")
    log = {name: rows[:, k] for k, name in enumerate(ACTION_LOG_COLUMNS)}
    for name in ("action", "action_end", "match_size", "action_set_size"):
        log[name] = log[name].astype(np.int64)
    log["cause"] = CAUSE_NAMES[codes]
    return log


def scenario_text(path) -> str:
    """The scenario TOML as given, so a run can be repeated or inspected."""
    with opened(path) as f:
        text = text_dataset(f, "scenario")
        if text is None:
            raise HistoryError(f"{source_name(f)}: no /scenario dataset")
        return text


def resolved_scenario(path) -> dict:
    """The validated scenario with every default filled in (what the run actually used)."""
    with opened(path) as f:
        resolved = resolved_json(f)
        if resolved is None:
            raise HistoryError(f"{source_name(f)}: no /scenario_resolved dataset")
        return resolved


def changes_fired(path, run: int) -> dict[str, np.ndarray]:
    """The scenario changes run ``run`` applied, one entry each in the order it
    applied them (``runs/<i>/changes_fired``): ``index`` (its place in
    ``[[changes]]``), ``trial`` (the trial it fired in) and ``time`` (simulated
    seconds since the run began).  A run that applied none has no record, and
    neither has a history written before the record was kept: for those, the
    ``at_trial`` changes before the trials the run did are given (what the run
    applied: by trial, file order within one), each at the start of its trial
    (``time`` NaN where the history has no ``trials/start_time``)."""
    with opened(path) as f:
        g = run_group(f, run)
        found = fired_datasets(g)
        resolved = resolved_json(f)
        changes = resolved.get("changes", []) if resolved is not None else []
        if found:
            out = {key: read_dataset(ds) for key, ds in found.items()}
            index = out["index"]
            if index.size and (index.min() < 0 or index.max() >= len(changes)):
                raise HistoryError(f"{source_name(f)}: {object_path(found['index'])} names a change outside "
                                   f"0..{len(changes) - 1}, the scenario's [[changes]] (the file is damaged)")
            return {"index": index.astype(np.int64), "trial": out["trial"].astype(np.int64),
                    "time": out["time"].astype(np.float64)}
        done = attribute(g, "trials_done", int)
        if done is None:
            done = len(series(g, "steps"))
        start = series(g, "start_time") * tick_seconds(f)
        rows = sorted((c["at_trial"], i) for i, c in enumerate(changes) if "at_trial" in c and c["at_trial"] < done)
    return {
        "index": np.array([i for _, i in rows], dtype=np.int64),
        "trial": np.array([t for t, _ in rows], dtype=np.int64),
        "time": np.array([start[t] if t < len(start) else np.nan for t, _ in rows], dtype=np.float64),
    }


def fired_changes(path, run: int) -> list[tuple[int, int]]:
    """``(index, trial)`` of each change run ``run`` applied, in order (:func:`changes_fired`): what
    :func:`ncs_des.kernel.changes.replay` takes as ``fired``."""
    fired = changes_fired(path, run)
    return list(zip(fired["index"].tolist(), fired["trial"].tolist(), strict=True))


def change_trials(path, run: int | None = None) -> list[int]:
    """The trial of each non-stationary change, in scenario order (for marking
    plots): an ``at_trial`` change's ``at_trial``; a change ``at_time``, which
    fires at a simulated time and so at a trial that differs from run to run,
    the trial it fired in (:func:`changes_fired`): in run ``run``, or with
    ``run`` None the median over the runs it fired in (of two middle ones the
    lower: a trial some run fired it in).  A timed change that fired in no run
    (of those asked) is left out."""
    with opened(path) as f:
        changes = resolved_scenario(f).get("changes", [])
        if all("at_trial" in c for c in changes):
            return [c["at_trial"] for c in changes]
        runs = [i for i, _ in run_groups(f)] if run is None else [int(run)]
        fired = [changes_fired(f, r) for r in runs]
    out = []
    for i, c in enumerate(changes):
        if "at_trial" in c:
            out.append(c["at_trial"])
            continue
        at = sorted(int(t) for record in fired for t in record["trial"][record["index"] == i][:1])
        if at:
            out.append(at[(len(at) - 1) // 2])
    return out


# ------------------------------------------------------- what the run was
def world_kind(path) -> str:
    """The world kind of the run (format 1: read from the resolved scenario)."""
    with opened(path) as f:
        kind = attribute(f, "world_kind", str)
        return kind if kind is not None else str(resolved_scenario(f).get("world", {}).get("kind", ""))


def tick_seconds(path) -> float:
    """Simulated seconds per kernel tick (format 1: the built-in kind's tick)."""
    with opened(path) as f:
        tick = attribute(f, "tick_seconds", float)
        return tick if tick is not None else 0.001 if world_kind(f) == "arena" else 1.0


def actions_last(path) -> bool:
    """Whether the world's actions last (a robot arena: time to goal, bumps...)."""
    with opened(path) as f:
        last = attribute(f, "actions_last", bool)
        return last if last is not None else world_kind(f) == "arena"


def plugins_used(path) -> dict:
    """Which plugin, package and version served each stage, and the observers
    (``{}`` for a format 1 history, which did not record it)."""
    with opened(path) as f:
        return attribute(f, "plugins", dict, {})


def scenario_path(path) -> str:
    """The scenario file's path as it was given to ``ncs-des run``."""
    with opened(path) as f:
        return attribute(f, "scenario_path", str, "")


def metadata(path) -> dict:
    """Which code, machine and command wrote the history, and when (:mod:`.metadata`): a dict with
    the keys ``version``, ``git_commit``, ``git_dirty``, ``python``, ``numpy``, ``h5py``,
    ``pymunk``, ``cpus``, ``started``, ``finished``, ``command`` (and ``host`` where
    ``record.host = true``), None for what is not known.  A history written before the metadata
    was recorded gives None for all but the versions its ``versions`` attribute holds."""
    with opened(path) as f:
        recorded = root_metadata(f)
        if recorded is not None:
            return recorded
        out = run_metadata.empty()
        known = attribute(f, "versions", dict, {})
        for key, package in (("version", "ncs-des"), ("python", "python"), ("numpy", "numpy"), ("h5py", "h5py"),
                             ("pymunk", "pymunk")):
            value = known.get(package)
            out[key] = value if isinstance(value, str) and value != "absent" else None
        return out
