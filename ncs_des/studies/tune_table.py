"""A tuning study's results from its ``study.json``: the best trial, the top
ten, one row per trial (``ncs-des summary DIR``, ``--csv``).

``study.json`` is read as data, each field checked; the Optuna database is not
opened (:func:`ncs_des.studies.tune.optuna_study` opens it to plot).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from ..analysis.tables import aligned
from ..errors import HistoryError
from .sweep import RECORD

TOP = 10


def _trials(folder: Path) -> tuple[dict, list[dict]]:
    """The record's study and its trials (file, values, state, value, trial), checked."""
    record = folder / RECORD
    try:
        data = json.loads(record.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise HistoryError(f"{record}: cannot be read ({exc})") from None
    points = data.get("points") if isinstance(data, dict) else None
    if not isinstance(points, list):
        raise HistoryError(f"{record}: points: expected a list of trials")
    for key in ("search", "objective"):
        if not isinstance(data.get(key, {}), dict):
            raise HistoryError(f"{record}: {key}: expected a table (a JSON object)")
    for i, p in enumerate(points):
        ok = (isinstance(p, dict) and isinstance(p.get("file"), str) and isinstance(p.get("values"), dict)
              and isinstance(p.get("state"), str) and isinstance(p.get("trial"), int)
              and (p.get("value") is None or isinstance(p.get("value"), int | float)))
        if not ok:
            raise HistoryError(f"{record}: points[{i}]: expected file, values, state, trial and a number or null "
                               "value")  # fmt: skip
    return data, points


def _direction(data: dict) -> str:
    return (data.get("objective") or {}).get("direction", "minimize")


def ranked(folder) -> tuple[dict, list[dict]]:
    """The study and its complete trials, best first (ties: the earlier trial first)."""
    data, points = _trials(Path(folder))
    return data, _best_first(data, points)


def _best_first(data: dict, points: list[dict]) -> list[dict]:
    sign = -1.0 if _direction(data) == "maximize" else 1.0
    done = [p for p in points if p["state"] == "complete" and p["value"] is not None and math.isfinite(p["value"])]
    return sorted(done, key=lambda p: (sign * p["value"], p["trial"]))


def trial_table(folder) -> tuple[list[str], list[list]]:
    """``(columns, rows)``: one row per trial, in its order: number, state, objective, each searched key, file."""
    data, points = _trials(Path(folder))
    keys = list(data.get("search") or {})
    columns = ["trial", "state", "objective", *keys, "file"]
    rows = [[p["trial"], p["state"], p["value"], *(p["values"].get(k, "") for k in keys), p["file"]] for p in points]
    return columns, rows


def format_tune(folder) -> str:
    """The study's counts by state, its best trial and its top ten, as text."""
    data, points = _trials(Path(folder))
    best = _best_first(data, points)
    objective = data.get("objective") or {}
    keys = list(data.get("search") or {})  # (both checked to be tables)
    counts: dict[str, int] = {}
    for p in points:
        counts[p["state"]] = counts.get(p["state"], 0) + 1
    what = f"{objective.get('combine', 'mean')} {objective.get('metric', '?')} ({_direction(data)})"
    lines = [f"{folder}: {len(points)} trials ({', '.join(f'{n} {s}' for s, n in counts.items()) or 'none'}); "
             f"objective: {what} over {data.get('replicates', '?')} replicates"]
    if not best:
        return "\n".join([*lines, "no complete trial yet"])
    top = best[0]
    lines.append(f"best: trial {top['trial']}, {top['value']:.6g} ({top['file']})")
    lines += [f"  {k} = {top['values'].get(k, '')}" for k in keys]
    lines.append(f"top {min(TOP, len(best))}:")
    body = [[str(p["trial"]), f"{p['value']:.4g}", *(str(p["values"].get(k, "")) for k in keys)] for p in best[:TOP]]
    lines.append(aligned(["trial", "objective", *keys], body))
    return "\n".join(lines)
