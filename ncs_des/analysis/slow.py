"""Where a slow trial's time went: ``ncs-des trials OUT.h5 --run R --slow F``.

A trial is *slow* when it took more than ``factor`` times the optimum (time
to goal against ``optimal_time`` in the robot arena, steps against
``optimal_steps`` in a maze), the run's own optimum by default (the world's
at the run's end, else the fresh world's).  For each slow trial of one run:

* ``bumps``, ``timeouts``, ``drops``: how many actions each ended (the
  per-trial counts), and with an action log (``record.actions_every``) the
  seconds of those actions (``bump_s``... a bump's reversal included);
* with a trajectory (logged with every action log): ``circling_s``, the
  seconds spent turning one way after a full turn (360 degrees) of it already
  -- the robot going round on the spot; and ``revisit_s``, the seconds spent
  within ``radius`` metres of a place it had been at least ``lag`` seconds
  before -- loops over the same ground, bump loops among them.

The figures overlap (a bump loop's actions are bumps and revisits at once);
each says how much of the trial one pattern took.  Definitions in
docs/arena.md, "Where a slow trial's time went".
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import NcsError
from ..history.assemble import source_name
from ..history.guarded import attribute
from ..history.reader import action_log, actions_last, logged_trials, opened, run_group, trajectory, trials
from ..kernel.outcomes import Cause

#: a full turn, radians
FULL_TURN = 2 * math.pi
#: heading change (radians) of one logged stretch below which the robot is going straight
STRAIGHT = 1e-3
#: the causes whose actions' seconds are counted, and their column names
CAUSE_SECONDS = {Cause.BUMP: "bump_s", Cause.TIMEOUT: "timeout_s", Cause.DROPPED: "drop_s"}
ARENA_COLUMNS = ("trial", "time_s", "x_optimum", "reached", "bumps", "bump_s", "timeouts", "timeout_s", "drops",
                 "drop_s", "circling_s", "revisit_s")  # fmt: skip
MAZE_COLUMNS = ("trial", "steps", "x_optimum")


def seconds_by_cause(log: dict) -> dict[str, float]:
    """Seconds of the actions that bumps, time-outs and drops ended, from an
    action log (:func:`~ncs_des.history.reader.action_log`)."""
    return {name: float(log["duration"][log["cause"] == str(cause)].sum()) for cause, name in CAUSE_SECONDS.items()}


def circling_seconds(path: np.ndarray) -> float:
    """Seconds of ``path`` ((n, 4) rows of seconds, x, y, heading) spent
    turning one way after a full turn of it already: within each run of
    stretches that all turn the same way (more than :data:`STRAIGHT` each),
    the stretches that begin with :data:`FULL_TURN` or more behind them."""
    dt = np.diff(path[:, 0])
    dh = np.diff(np.unwrap(path[:, 3]))
    way = np.where(np.abs(dh) > STRAIGHT, np.sign(dh), 0.0)
    if way.size == 0:
        return 0.0
    turned = np.abs(dh) * (way != 0)
    starts = np.r_[True, way[1:] != way[:-1]]  # each run of one way (or of going straight) starts here
    run = np.cumsum(starts) - 1
    total = np.cumsum(turned)
    before_run = (total - turned)[starts]  # turned before each run began
    behind = total - turned - before_run[run]  # turned in this run before this stretch
    return float(dt[(way != 0) & (behind >= FULL_TURN - 1e-9)].sum())


def revisit_seconds(path: np.ndarray, radius: float, lag: float, block: int = 512) -> float:
    """Seconds of ``path`` spent within ``radius`` of a place it had been at
    least ``lag`` seconds before: the stretches (pose to pose) whose end is
    that close to some earlier pose that old."""
    t, xy = path[:, 0], path[:, 1:3]
    if len(t) < 2:
        return 0.0
    found = np.zeros(len(t) - 1, dtype=bool)
    for lo in range(1, len(t), block):  # the end pose of stretch i is pose i + 1
        ends = slice(lo, min(lo + block, len(t)))
        near = np.hypot(*(xy[ends, None, :] - xy[None, :, :]).transpose(2, 0, 1)) <= radius
        old = t[None, :] <= t[ends, None] - lag
        found[lo - 1 : ends.stop - 1] = (near & old).any(axis=1)
    return float(np.diff(t)[found].sum())


def run_optimum(f, run: int, name: str) -> float:
    """The run's recorded optimum ``name``, else the history's; NaN if neither has one."""
    value = attribute(run_group(f, run), name, float)
    return value if value is not None else attribute(f, name, float, math.nan)


def slow_trials(path, run: int = 0, factor: float = 1.5, optimum: float | None = None, radius: float = 0.1,
                lag: float = 5.0) -> dict:  # fmt: skip
    """The slow trials of ``run``: ``{"columns", "rows", "optimum", "trials",
    "unit", "logged", "paths"}``; ``rows`` one per slow trial, in order, with
    NaN where the action log or trajectory it needs was not recorded;
    ``logged`` / ``paths``: the run's trials with an action log / a trajectory."""
    if not factor >= 0:
        raise NcsError(f"--slow: expected a number >= 0, got {factor}")
    if optimum is not None and not optimum > 0:
        raise NcsError(f"--optimum: expected a number > 0, got {optimum}")
    with opened(path) as f:
        timed = actions_last(f)
        measure, best, columns = (("time_to_goal", "optimal_time", ARENA_COLUMNS) if timed
                                  else ("steps", "optimal_steps", MAZE_COLUMNS))
        optimum = run_optimum(f, run, best) if optimum is None else float(optimum)
        if math.isnan(optimum):
            raise NcsError(f"{source_name(f)}: run {run} has no {best} recorded; give one with --optimum")
        names = ("trial", measure, "reached", "bumps", "timeouts", "drops") if timed else ("trial", measure)
        table = {name: trials(f, name, [run])[0] for name in names}
        done = ~np.isnan(table["trial"])
        slow = done & (table[measure] > factor * optimum)
        logged, paths = set(logged_trials(f, run, "action_logs")), set(logged_trials(f, run, "trajectories"))
        rows = []
        for i in np.flatnonzero(slow):
            trial = int(table["trial"][i])
            row = {"trial": trial, columns[1]: float(table[measure][i]),
                   "x_optimum": float(table[measure][i] / optimum)}
            if timed:
                row.update(reached=int(table["reached"][i]), bumps=int(table["bumps"][i]),
                           timeouts=int(table["timeouts"][i]),
                           drops=int(table["drops"][i]))  # fmt: skip
                row.update(seconds_by_cause(action_log(f, run, trial)) if trial in logged
                           else dict.fromkeys(CAUSE_SECONDS.values(), math.nan))
                if trial in paths:
                    pose = trajectory(f, run, trial)
                    row.update(circling_s=circling_seconds(pose), revisit_s=revisit_seconds(pose, radius, lag))
                else:
                    row.update(circling_s=math.nan, revisit_s=math.nan)
            rows.append([row[c] for c in columns])
    return {"columns": list(columns), "rows": rows, "optimum": optimum, "trials": int(done.sum()),
            "unit": "s" if timed else "steps", "logged": sorted(logged), "paths": sorted(paths)}  # fmt: skip


__all__ = ["circling_seconds", "revisit_seconds", "seconds_by_cause", "slow_trials"]
