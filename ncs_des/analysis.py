"""Read a history file (``.h5`` or ``.h5.partial``) back as numpy arrays.

The layout is written by the recorder and is fixed: root attributes
(``format = "ncs-des-history"``), ``/scenario`` (TOML text),
``/scenario_resolved`` (JSON), and one group per run under ``/runs/<i>`` with
per-trial 1-D datasets in ``trials/`` and optional population snapshots in
``snapshots/``.  Runs may have different lengths (a killed run stops early),
so per-trial data comes back NaN-padded to the longest run.

Every function takes the path of the history (or an already open
:class:`h5py.File`, which is then left open).  Problems with the file are
:class:`~ncs_des.errors.HistoryError` with one line naming the file and what
is wrong, e.g.::

    out/woods1.h5: no per-trial dataset 'stpes' (available: covers, ..., steps)
"""

from __future__ import annotations

import json
import math
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import h5py
import numpy as np

from .errors import HistoryError

FORMAT = "ncs-des-history"
FORMAT_VERSION = 1
LAST_LEARNING_TRIALS = 1000  # window of learning trials behind summary()["mean_match_size"]
SUMMARY_WINDOW = 50  # the paper's moving-average window for steps to food


def _text(value) -> str:
    """Attributes and scalar string datasets come back as bytes or str; make them str."""
    return value.decode("utf-8") if isinstance(value, bytes) else str(value)


def open_history(path) -> h5py.File:
    """Open a history read-only, after checking it is one (so callers get a clear error).

    A ``.h5.partial`` still held by a running writer may be locked; it is then
    reopened without HDF5 file locking, since we only read.
    """
    p = Path(path)
    if not p.is_file():
        raise HistoryError(f"{p}: no such history file")
    if not h5py.is_hdf5(p):
        raise HistoryError(f"{p}: not an HDF5 file")
    try:
        f = h5py.File(p, "r")
    except OSError:
        try:
            f = h5py.File(p, "r", locking=False)
        except OSError as exc:
            raise HistoryError(f"{p}: cannot read HDF5 file ({exc})") from None
    fmt = f.attrs.get("format")
    if fmt is None or _text(fmt) != FORMAT:
        f.close()
        raise HistoryError(f"{p}: not an ncs-des history (root attribute 'format' is not {FORMAT!r})")
    version = int(f.attrs.get("format_version", FORMAT_VERSION))
    if version > FORMAT_VERSION:
        f.close()
        raise HistoryError(f"{p}: history format_version {version} is newer than this reader ({FORMAT_VERSION})")
    return f


@contextmanager
def _opened(path) -> Iterator[h5py.File]:
    """Yield an open history; close it afterwards only if we opened it here."""
    if isinstance(path, h5py.File):
        yield path
        return
    f = open_history(path)
    try:
        yield f
    finally:
        f.close()


def _run_groups(f: h5py.File) -> list[tuple[int, h5py.Group]]:
    """(index, group) of every run, in numeric order (``10`` after ``9``, not after ``1``)."""
    runs = f.get("runs")
    if runs is None:
        return []
    return sorted((int(k), runs[k]) for k in runs if k.isdigit())


def _run_group(f: h5py.File, run: int) -> h5py.Group:
    for i, g in _run_groups(f):
        if i == int(run):
            return g
    known = [i for i, _ in _run_groups(f)]
    raise HistoryError(f"{f.filename}: no run {run} (runs: {known})")


def run_indices(path) -> list[int]:
    """Indices of the runs in the file, sorted numerically (group names are strings)."""
    with _opened(path) as f:
        return [i for i, _ in _run_groups(f)]


def _names_in(f: h5py.File) -> list[str]:
    names: set[str] = set()
    for _, g in _run_groups(f):
        t = g.get("trials")
        if t is not None:
            names.update(k for k in t if isinstance(t[k], h5py.Dataset))
    return sorted(names)


def trial_names(path) -> list[str]:
    """Names of the per-trial datasets present in any run, sorted (what ``trials`` accepts)."""
    with _opened(path) as f:
        return _names_in(f)


def _series(g: h5py.Group, name: str) -> np.ndarray:
    """One run's per-trial dataset as float64 (empty if the run lacks it)."""
    ds = g.get(f"trials/{name}")
    return np.empty(0) if ds is None else np.asarray(ds[()], dtype=np.float64).reshape(-1)


def trials(path, name: str, runs=None) -> np.ndarray:
    """Per-trial dataset ``name`` for ``runs`` (default all) as (n_runs, n_trials_max) float64.

    Runs shorter than the longest are padded with NaN, so a killed run does not
    shift or truncate the others.
    """
    with _opened(path) as f:
        available = _names_in(f)
        if name not in available:
            listed = ", ".join(available) or "none"
            raise HistoryError(f"{f.filename}: no per-trial dataset {name!r} (available: {listed})")
        wanted = run_indices(f) if runs is None else [int(r) for r in runs]
        rows = [_series(_run_group(f, r), name) for r in wanted]
    width = max((len(r) for r in rows), default=0)
    out = np.full((len(rows), width), np.nan)
    for i, row in enumerate(rows):
        out[i, : len(row)] = row
    return out


def hidden_distribution(path, runs=None) -> np.ndarray:
    """Rules with ``h`` connected hidden nodes after each trial: ``(n_runs,
    n_trials_max, hidden_max + 1)`` float64, NaN-padded like :func:`trials`."""
    with _opened(path) as f:
        wanted = run_indices(f) if runs is None else [int(r) for r in runs]
        rows = []
        for r in wanted:
            ds = _run_group(f, r).get("trial_arrays/hidden_counts")
            if ds is None:
                raise HistoryError(f"{f.filename}: run {r} has no per-trial dataset 'hidden_counts'")
            rows.append(np.asarray(ds[()], dtype=np.float64))
    width = max((len(r) for r in rows), default=0)
    depth = max((r.shape[1] for r in rows), default=0)
    out = np.full((len(rows), width, depth), np.nan)
    for i, row in enumerate(rows):
        out[i, : len(row), : row.shape[1]] = row
    return out


def moving_average(x, window: int = 50) -> np.ndarray:
    """Trailing moving average along the last axis (the paper's performance measure).

    Entry t is the mean of ``x[..., t-window+1 .. t]``; the first ``window-1``
    entries average over what is available.  Works row-wise on 2-D input.
    Computed from a cumulative sum, so a NaN poisons every later entry of its
    row (fine for the trailing NaN padding of ``trials``).
    """
    if int(window) < 1:
        raise ValueError(f"moving_average: window must be >= 1, got {window}")
    a = np.asarray(x, dtype=np.float64)
    n = a.shape[-1]
    c = np.concatenate([np.zeros(a.shape[:-1] + (1,)), np.cumsum(a, axis=-1)], axis=-1)
    hi = np.arange(1, n + 1)
    lo = np.maximum(0, hi - int(window))
    return (c[..., hi] - c[..., lo]) / (hi - lo)


def mean_over_runs(a: np.ndarray) -> np.ndarray:
    """Column means over runs, ignoring NaN padding (NaN where no run has data, no warning)."""
    a = np.asarray(a, dtype=np.float64)
    ok = np.isfinite(a)
    count = ok.sum(axis=0)
    total = np.where(ok, a, 0.0).sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def run_mean_moving_average(path, name: str, window: int = 50, runs=None) -> tuple[np.ndarray, np.ndarray]:
    """(per-run moving averages, their mean over runs) of a per-trial dataset: what figures plot."""
    per_run = moving_average(trials(path, name, runs), window)
    return per_run, mean_over_runs(per_run)


def snapshots(path, run: int) -> dict[str, np.ndarray]:
    """Population snapshots of one run, keyed by dataset path (``fitness``, ``genes/w_in``, ...).

    Empty dict when the run took none, so callers need not special-case it.
    """
    with _opened(path) as f:
        g = _run_group(f, run).get("snapshots")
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
    with _opened(path) as f:
        g = _run_group(f, run).get("trajectories")
        return sorted(int(k) for k in g) if g is not None else []


def trajectory(path, run: int, trial: int) -> np.ndarray:
    """The logged path of one trial: ``(n, 4)`` rows of (seconds into the trial, x, y, heading)."""
    with _opened(path) as f:
        ds = _run_group(f, run).get(f"trajectories/{int(trial)}")
        if ds is None:
            raise HistoryError(f"{f.filename}: run {run} has no trajectory for trial {trial}")
        return ds[()]


def scenario_text(path) -> str:
    """The scenario TOML as given, so a run can be repeated or inspected."""
    with _opened(path) as f:
        if "scenario" not in f:
            raise HistoryError(f"{f.filename}: no /scenario dataset")
        return _text(f["scenario"][()])


def resolved_scenario(path) -> dict:
    """The validated scenario with every default filled in (what the run actually used)."""
    with _opened(path) as f:
        if "scenario_resolved" not in f:
            raise HistoryError(f"{f.filename}: no /scenario_resolved dataset")
        try:
            return json.loads(_text(f["scenario_resolved"][()]))
        except json.JSONDecodeError as exc:
            raise HistoryError(f"{f.filename}: /scenario_resolved is not valid JSON ({exc})") from None


def change_trials(path) -> list[int]:
    """``at_trial`` of each non-stationary change, in scenario order (for marking plots)."""
    return [int(c["at_trial"]) for c in resolved_scenario(path).get("changes", [])]


def _mean(values) -> float:
    """Mean of the finite values, NaN if there are none (no warning)."""
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    return float(v.mean()) if v.size else math.nan


def _run_summary(g: h5py.Group) -> dict[str, float]:
    """One run's contributions to ``summary`` (NaN where the run has no such trials)."""
    steps, exploit, mu, match = (_series(g, n) for n in ("steps", "exploit", "mean_mu", "mean_match_size"))
    n = min(len(steps), len(exploit))
    learning = np.flatnonzero(exploit[:n] == 0)
    ma = moving_average(steps[:n], SUMMARY_WINDOW)
    return {
        "exploit_steps": _mean(steps[:n][exploit[:n] == 1]),
        "learning_steps_ma50": float(ma[learning[-1]]) if learning.size else math.nan,
        "final_mean_mu": float(mu[-1]) if mu.size else math.nan,
        "first_mean_mu": float(mu[0]) if mu.size else math.nan,
        "mean_match_size": _mean(match[learning[-LAST_LEARNING_TRIALS:]]) if learning.size else math.nan,
    }


def summary(path) -> dict:
    """Headline numbers of a history, averaged over runs (what the CLI prints after a run).

    ``exploit_steps``: mean steps to food over the exploit trials;
    ``learning_steps_ma50``: the 50-trial moving average of steps at the last
    learning trial; ``final_mean_mu`` / ``first_mean_mu``: mean mutation rate
    after the last / first trial; ``mean_match_size``: mean [M] size over the
    last 1000 learning trials.  Each is the mean over the runs that have it.
    """
    with _opened(path) as f:
        groups = [g for _, g in _run_groups(f)]
        per_run = [_run_summary(g) for g in groups]
        done = [int(g.attrs.get("trials_done", len(_series(g, "steps")))) for g in groups]
        optimal = [float(g.attrs["optimal_steps"]) for g in groups if "optimal_steps" in g.attrs]
        out = {
            "runs": len(groups),
            "trials": max(done, default=0),
            "complete_runs": sum(bool(g.attrs.get("complete", False)) for g in groups),
            "optimal_steps": optimal[0] if optimal else math.nan,
        }
    keys = ("exploit_steps", "learning_steps_ma50", "final_mean_mu", "first_mean_mu", "mean_match_size")
    out.update({k: _mean([r[k] for r in per_run]) for k in keys})
    if "time_to_goal" in trial_names(path):
        out["arena"] = arena_summary(path)
        out["changes"] = [
            change_response(path, t, name="time_to_goal", window=ARENA_WINDOW, margin=None)
            for t in sorted(set(change_trials(path)))
        ]
    else:
        out["changes"] = [change_response(path, t) for t in sorted(set(change_trials(path)))]
    return out


#: trials averaged for the arena's headline numbers (robot runs are a few hundred trials)
ARENA_WINDOW = 20


def arena_summary(path) -> dict:
    """Headline numbers of a robot-arena history (means over runs).

    ``time_first`` / ``time_last``: mean time to goal (simulated seconds) over
    the first and the last :data:`ARENA_WINDOW` trials; ``optimal_time``: the
    scripted controller's; ``bumps`` / ``timeouts`` per trial over the last
    window; ``reached``: share of all trials that ended at the goal;
    ``mean_hidden``: after the last trial; ``speedup``: simulated seconds per
    wall-clock second of the whole run (``sim_time`` / ``wall_seconds``)."""
    with _opened(path) as f:  # one open for all the reads below
        optimal = float(f.attrs.get("optimal_time", math.nan))
        sim = [float(g.attrs["sim_time"]) / 1000.0 for _, g in _run_groups(f) if "sim_time" in g.attrs]  # ms ticks
        wall = [float(g.attrs["wall_seconds"]) for _, g in _run_groups(f) if "wall_seconds" in g.attrs]
        w = ARENA_WINDOW

        def last(name):
            return _mean(np.nanmean(trials(f, name)[:, -w:], axis=1))

        return {
            "optimal_time": optimal,
            "time_first": _mean(np.nanmean(trials(f, "time_to_goal")[:, :w], axis=1)),
            "time_last": last("time_to_goal"),
            "bumps": last("bumps"),
            "timeouts": last("timeouts"),
            "reached": _mean(trials(f, "reached")),
            "mean_hidden": _mean(trials(f, "mean_hidden")[:, -1]),
            "speedup": _mean([a / b for a, b in zip(sim, wall) if b > 0]),
        }


#: a change counts as recovered from when the run-mean moving average of steps
#: is back within this many steps of its value just before the change
RECOVERY_MARGIN = 0.5


def change_response(
    path, trial: int, window: int = SUMMARY_WINDOW, horizon: int = 5000, name: str = "steps", margin=RECOVERY_MARGIN
) -> dict:
    """How the runs answered a change applied before ``trial`` (means over runs).

    ``steps_before``: the moving average of steps at the last trial before the
    change; ``steps_peak`` / ``peak_trial``: its highest value within
    ``horizon`` trials after; ``recovered_trial``: the first later trial at
    which it is back within :data:`RECOVERY_MARGIN` of ``steps_before`` (None
    if not within the horizon); ``mu_before``, ``mu_peak`` / ``mu_peak_trial``:
    the same for the mean mutation rate (no smoothing).  ``name`` picks the
    performance measure (the arena: ``time_to_goal``); ``margin=None`` counts
    "back" as within 25% of the value before."""
    _, steps = run_mean_moving_average(path, name, window)
    mu = mean_over_runs(trials(path, "mean_mu"))
    end = min(len(steps), trial + horizon)
    out = {"trial": trial, "measure": name, "within": "25%" if margin is None else margin, "steps_before": math.nan, "steps_peak": math.nan, "peak_trial": None,
           "recovered_trial": None, "mu_before": math.nan, "mu_peak": math.nan, "mu_peak_trial": None}
    if trial < 1 or trial >= end:
        return out
    after = steps[trial:end]
    peak = int(np.nanargmax(after))
    out.update(steps_before=float(steps[trial - 1]), steps_peak=float(after[peak]), peak_trial=trial + peak)
    allowance = 0.25 * steps[trial - 1] if margin is None else margin
    back = np.flatnonzero(after[peak:] <= steps[trial - 1] + allowance)
    if len(back):
        out["recovered_trial"] = trial + peak + int(back[0])
    mu_after = mu[trial:end]
    mu_peak = int(np.nanargmax(mu_after))
    out.update(mu_before=float(mu[trial - 1]), mu_peak=float(mu_after[mu_peak]), mu_peak_trial=trial + mu_peak)
    return out


def _num(value, fmt: str = ".2f") -> str:
    value = math.nan if value is None else float(value)
    return "n/a" if math.isnan(value) else format(value, fmt)


def _format_arena(a: dict) -> str:
    w = ARENA_WINDOW
    return (
        f"time to goal: first {w} trials {_num(a['time_first'], '.1f')} s, last {w} trials "
        f"{_num(a['time_last'], '.1f')} s, scripted optimum {_num(a['optimal_time'], '.1f')} s; "
        f"last {w}: {_num(a['bumps'])} bumps, {_num(a['timeouts'])} time-outs per trial; "
        f"goal reached in {_num(100 * a['reached'], '.0f')}% of trials; mean hidden nodes {_num(a['mean_hidden'])}; "
        f"{_num(a['speedup'], '.0f')}x real time"
    )


def format_summary(summary: dict) -> str:
    """A few lines for people: runs, steps to food against the optimum (or the
    arena's time to goal), mu, [M] size."""
    s = summary
    if "arena" in s:
        performance = _format_arena(s["arena"])
    else:
        performance = (
            f"steps to food: learning {_num(s.get('learning_steps_ma50'))} "
            f"({SUMMARY_WINDOW}-trial moving average at the last learning trial), "
            f"exploit {_num(s.get('exploit_steps'))}, optimum {_num(s.get('optimal_steps'), '.3f')}"
        )
    return "\n".join(
        [
            f"runs: {s.get('runs', 0)} ({s.get('complete_runs', 0)} complete), trials: {s.get('trials', 0)}",
            performance,
            f"mean mu: first trial {_num(s.get('first_mean_mu'), '.3f')}, "
            f"last trial {_num(s.get('final_mean_mu'), '.3f')}",
            f"mean [M] size: {_num(s.get('mean_match_size'), '.1f')} (last {LAST_LEARNING_TRIALS} learning trials)",
        ]
        + [_format_change(c) for c in s.get("changes", [])]
    )


def _format_change(c: dict) -> str:
    recovered = c["recovered_trial"]
    return (
        f"change at trial {c['trial']}: {c.get('measure', 'steps')} {_num(c['steps_before'])} before, peak {_num(c['steps_peak'])} "
        f"at trial {c['peak_trial']}, back within {c.get('within', RECOVERY_MARGIN)} by trial "
        f"{recovered if recovered is not None else 'n/a'}; mean mu {_num(c['mu_before'], '.4f')} before, "
        f"peak {_num(c['mu_peak'], '.4f')} at trial {c['mu_peak_trial']}"
    )
