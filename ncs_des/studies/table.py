"""A study's results, one row per point: the grid values and, over the
replicates, the mean and 95% interval of each headline figure
(``ncs-des summary DIR``, ``--csv``).

The figures are :func:`ncs_des.analysis.summary.per_run`'s: exploit-phase
steps and late learning steps for a maze, late time to goal and the share of
late trials reaching the goal for the arena, and for both the mean mutation
rate and the mean hidden nodes after the last trial.  The interval is
Student's t: mean +- t(0.975, n - 1) s / sqrt(n) over the n replicates done.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..analysis.summary import per_run
from ..analysis.tables import aligned
from ..errors import HistoryError
from ..history.schema import partial_path

#: t(0.975, df) for df = 1 .. 30; beyond, 1.96
T975 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145, 2.131,
        2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045,
        2.042)  # fmt: skip
MAZE = ("exploit_steps", "learning_steps_ma50", "final_mean_mu", "final_mean_hidden")
ARENA = ("time_last", "reached_last", "final_mean_mu", "final_mean_hidden")


def interval(values) -> tuple[float, float]:
    """Mean and half-width of the 95% t interval of the finite ``values`` (NaN, NaN if none; half-width NaN for one)."""
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    if not v.size:
        return math.nan, math.nan
    if v.size == 1:
        return float(v[0]), math.nan
    t = T975[v.size - 2] if v.size - 1 <= len(T975) else 1.96
    return float(v.mean()), float(t * v.std(ddof=1) / math.sqrt(v.size))


def is_study_folder(path) -> bool:
    return (Path(path) / "study.json").is_file()


def study_points(folder) -> tuple[list[dict], list[str]]:
    """The points ``study.json`` records (file, grid values, overrides) and the grid keys."""
    folder = Path(folder)
    try:
        points = json.loads((folder / "study.json").read_text(encoding="utf-8"))["points"]
        return points, (list(points[0]["values"]) if points else [])
    except (OSError, ValueError, KeyError, TypeError, IndexError) as exc:
        raise HistoryError(f"{folder}/study.json: not a study record ({exc})") from None


def study_table(folder) -> tuple[list[str], list[list]]:
    """``(columns, rows)``: per point its number, grid values, replicates done
    and, per figure, mean and half-width (``FIGURE``, ``FIGURE_pm``)."""
    folder = Path(folder)
    points, keys = study_points(folder)
    figures, rows = None, []
    for number, point in enumerate(points):
        out = folder / point["file"]
        source = out if out.is_file() else partial_path(out) if partial_path(out).is_dir() else None
        runs = per_run(source) if source is not None else []
        if figures is None and runs:
            figures = ARENA if "time_last" in runs[0] else MAZE
        rows.append((number, [point["values"][k] for k in keys], len(runs), runs))
    figures = figures or MAZE
    columns = ["point", *keys, "replicates", *(name for f in figures for name in (f, f"{f}_pm"))]
    table = []
    for number, values, done, runs in rows:
        cells = [number, *values, done]
        for f in figures:
            cells += list(interval([r.get(f, math.nan) for r in runs]))
        table.append(cells)
    return columns, table


def point_runs(folder) -> list[tuple[str, list[dict]]]:
    """Per point of the study, in its order: its name (``point N (KEY = VALUE, ...)``; a tuning
    study's ``trial N (...)``) and
    :func:`~ncs_des.analysis.summary.per_run` of the replicates it has done (finished or partial)."""
    folder = Path(folder)
    points, keys = study_points(folder)
    out = []
    for number, point in enumerate(points):
        history = folder / point["file"]
        source = history if history.is_file() else partial_path(history) if partial_path(history).is_dir() else None
        settings = ", ".join(f"{k} = {point['values'][k]}" for k in keys)
        label = f"trial {point['trial']}" if "trial" in point else f"point {number}"  # a tuning study's trial
        out.append((f"{label} ({settings})" if settings else label,
                    per_run(source) if source is not None else []))
    return out


def format_table(columns, rows) -> str:
    """The table as aligned text, ``mean +- half`` per figure."""
    fixed = columns.index("replicates") + 1
    head = columns[:fixed] + [c for c in columns[fixed::2]]
    body = []
    for row in rows:
        cells = [str(c) for c in row[:fixed]]
        for mean, half in zip(row[fixed::2], row[fixed + 1 :: 2], strict=False):
            cells.append("n/a" if math.isnan(mean) else f"{mean:.3g}" + ("" if math.isnan(half) else f" +- {half:.2g}"))
        body.append(cells)
    return aligned(head, body)


def groups_by(folder, key: str) -> list[tuple[str, list[tuple[str, Path]]]]:
    """The study's finished points grouped for ``plot DIR --by KEY``: one group per
    setting of the other grid keys (its description), each with one
    ``(value of KEY, history)`` per point."""
    folder = Path(folder)
    points, keys = study_points(folder)
    if key not in keys:
        raise HistoryError(f"{folder}: --by {key}: not a grid key of the study (grid keys: {', '.join(keys)})")
    groups: dict[str, list] = {}
    for point in points:
        if not (folder / point["file"]).is_file():
            continue
        others = ", ".join(f"{k} = {v}" for k, v in point["values"].items() if k != key)
        groups.setdefault(others, []).append((f"{key} = {point['values'][key]}", folder / point["file"]))
    return list(groups.items())
