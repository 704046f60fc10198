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
"""

from __future__ import annotations

import json
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import h5py
import numpy as np

from ..errors import HistoryError
from .assemble import in_memory, is_partial, source_name
from .schema import FORMAT, FORMAT_VERSION, READABLE_VERSIONS, partial_path


def as_text(value) -> str:
    """Attributes and scalar string datasets come back as bytes or str; make them str."""
    return value.decode("utf-8") if isinstance(value, bytes) else str(value)


def open_history(path) -> h5py.File:
    """Open a history read-only, after checking it is one (so callers get a clear error).

    ``path`` is a history file (``OUT.h5``) or the folder of a history still
    being written, or left by a killed run (``OUT.h5.partial``), which is read
    as one file in memory.
    """
    p = Path(path)
    if is_partial(p):
        f = in_memory(p)
    else:
        if not p.is_file():
            hint = f" (a partial history is at {partial_path(p)})" if is_partial(partial_path(p)) else ""
            raise HistoryError(f"{p}: no such history file{hint}")
        if not h5py.is_hdf5(p):
            raise HistoryError(f"{p}: not an HDF5 file")
        try:
            f = h5py.File(p, "r")
        except OSError as exc:
            raise HistoryError(f"{p}: cannot read HDF5 file ({exc})") from None
    fmt = f.attrs.get("format")
    if fmt is None or as_text(fmt) != FORMAT:
        f.close()
        raise HistoryError(f"{p}: not an ncs-des history (root attribute 'format' is not {FORMAT!r})")
    version = int(f.attrs.get("format_version", 1))
    if version not in READABLE_VERSIONS:
        f.close()
        raise HistoryError(
            f"{p}: history format_version {version} is not one this reader knows "
            f"({', '.join(map(str, READABLE_VERSIONS))}; this is ncs-des writing version {FORMAT_VERSION})"
        )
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


def run_groups(f: h5py.File) -> list[tuple[int, h5py.Group]]:
    """(index, group) of every run, in numeric order (``10`` after ``9``, not after ``1``)."""
    runs = f.get("runs")
    if runs is None:
        return []
    return sorted((int(k), runs[k]) for k in runs if k.isdigit())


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
    names: set[str] = set()
    for _, g in run_groups(f):
        t = g.get("trials")
        if t is not None:
            names.update(k for k in t if isinstance(t[k], h5py.Dataset))
    return sorted(names)


def trial_names(path) -> list[str]:
    """Names of the per-trial datasets present in any run, sorted (what ``trials`` accepts)."""
    with opened(path) as f:
        return _names_in(f)


def series(g: h5py.Group, name: str) -> np.ndarray:
    """One run's per-trial dataset as float64 (empty if the run lacks it)."""
    ds = g.get(f"trials/{name}")
    return np.empty(0) if ds is None else np.asarray(ds[()], dtype=np.float64).reshape(-1)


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
            ds = run_group(f, r).get("trial_arrays/hidden_counts")
            if ds is None:
                raise HistoryError(f"{source_name(f)}: run {r} has no per-trial dataset 'hidden_counts'")
            rows.append(np.asarray(ds[()], dtype=np.float64))
    width = max((len(r) for r in rows), default=0)
    depth = max((r.shape[1] for r in rows), default=0)
    out = np.full((len(rows), width, depth), np.nan)
    for i, row in enumerate(rows):
        out[i, : len(row), : row.shape[1]] = row
    return out


def snapshots(path, run: int) -> dict[str, np.ndarray]:
    """Population snapshots of one run, keyed by dataset path (``trial``, ``fitness``, ``ids``, ``genes/w_hidden``, ...).

    Empty dict when the run took none, so callers need not special-case it.
    """
    with opened(path) as f:
        g = run_group(f, run).get("snapshots")
        if g is None or "trial" not in g or len(g["trial"]) == 0:
            return {}
        out: dict[str, np.ndarray] = {}

        def take(key, obj):
            if isinstance(obj, h5py.Dataset):
                out[key] = obj[()]

        g.visititems(take)
        return out


def trajectory_trials(path, run: int) -> list[int]:
    """Trials of run ``run`` whose robot path was logged (robot arena), sorted."""
    with opened(path) as f:
        g = run_group(f, run).get("trajectories")
        return sorted(int(k) for k in g) if g is not None else []


def trajectory(path, run: int, trial: int) -> np.ndarray:
    """The logged path of one trial: ``(n, 4)`` rows of (seconds into the trial, x, y, heading)."""
    with opened(path) as f:
        ds = run_group(f, run).get(f"trajectories/{int(trial)}")
        if ds is None:
            raise HistoryError(f"{source_name(f)}: run {run} has no trajectory for trial {trial}")
        return ds[()]


def scenario_text(path) -> str:
    """The scenario TOML as given, so a run can be repeated or inspected."""
    with opened(path) as f:
        if "scenario" not in f:
            raise HistoryError(f"{source_name(f)}: no /scenario dataset")
        return as_text(f["scenario"][()])


def resolved_scenario(path) -> dict:
    """The validated scenario with every default filled in (what the run actually used)."""
    with opened(path) as f:
        if "scenario_resolved" not in f:
            raise HistoryError(f"{source_name(f)}: no /scenario_resolved dataset")
        try:
            return json.loads(as_text(f["scenario_resolved"][()]))
        except json.JSONDecodeError as exc:
            raise HistoryError(f"{source_name(f)}: /scenario_resolved is not valid JSON ({exc})") from None


def change_trials(path) -> list[int]:
    """``at_trial`` of each non-stationary change, in scenario order (for marking plots)."""
    return [int(c["at_trial"]) for c in resolved_scenario(path).get("changes", [])]


# ------------------------------------------------------- what the run was
def world_kind(path) -> str:
    """The world kind of the run (format 1: read from the resolved scenario)."""
    with opened(path) as f:
        if "world_kind" in f.attrs:
            return as_text(f.attrs["world_kind"])
        return str(resolved_scenario(f).get("world", {}).get("kind", ""))


def tick_seconds(path) -> float:
    """Simulated seconds per kernel tick (format 1: the built-in kind's tick)."""
    with opened(path) as f:
        if "tick_seconds" in f.attrs:
            return float(f.attrs["tick_seconds"])
        return 0.001 if world_kind(f) == "arena" else 1.0


def actions_last(path) -> bool:
    """Whether the world's actions last (a robot arena: time to goal, bumps...)."""
    with opened(path) as f:
        if "actions_last" in f.attrs:
            return bool(f.attrs["actions_last"])
        return world_kind(f) == "arena"


def plugins_used(path) -> dict:
    """Which plugin, package and version served each stage, and the observers
    (``{}`` for a format 1 history, which did not record it)."""
    with opened(path) as f:
        raw = f.attrs.get("plugins")
        return json.loads(as_text(raw)) if raw is not None else {}


def scenario_path(path) -> str:
    """The scenario file's path as it was given to ``ncs-des run``."""
    with opened(path) as f:
        return as_text(f.attrs.get("scenario_path", ""))
