"""A top-down picture of the robot arena with the path of one logged trial.

The geometry is not redrawn from constants: the arena world is rebuilt from
the scenario stored in the history (with the changes due by that trial
replayed) and its static pymunk shapes are drawn, so the picture shows what
the robot actually collided with.  The lit light is the one whose bumper the
path ends at (the lights alternate with every goal, so it is not a setting).
"""

from __future__ import annotations

from pathlib import Path
from typing import cast

import numpy as np
import pymunk
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from pydantic import ValidationError

from .. import analysis as an
from ..config.messages import format_validation
from ..config.scenario import change_list, world_config
from ..errors import HistoryError
from ..kernel.changes import replay
from ..worlds.arena import BOX, BUMPERS, Arena, ArenaConfig, PhototaxisWorld

COLOURS = {BOX: "saddlebrown"}


def arena_at(scenario: dict, trial: int, fired=None) -> Arena:
    """The arena of a resolved scenario as it stood during ``trial`` (its changes replayed: those
    before the trial, and a timed one that fired during it; ``fired``: the run's record of the changes
    it applied, :func:`~ncs_des.history.reader.fired_changes`, None: the ``at_trial`` ones due)."""
    world_cfg = cast(ArenaConfig, world_config(scenario["world"]))  # (an arena's scenario)
    world = PhototaxisWorld(world_cfg)
    replay(world, change_list(scenario.get("changes", []), world_cfg), trial, fired)
    return world.arena


def draw_arena(ax, arena: Arena, lit=None) -> None:
    """Every static shape of the space, and the two lights (filled: lit)."""
    for shape in arena.space.shapes:
        if shape.body.body_type != pymunk.Body.STATIC:
            continue  # the robot
        colour = COLOURS.get(shape.collision_type, "0.2")
        if shape.collision_type in BUMPERS:
            colour = "orange" if BUMPERS.index(shape.collision_type) == lit else "0.55"
        if hasattr(shape, "a"):
            ax.plot([shape.a.x, shape.b.x], [shape.a.y, shape.b.y], color=colour, lw=2.0)
        else:
            pts = [shape.body.local_to_world(v) for v in shape.get_vertices()]
            ax.fill([p.x for p in pts], [p.y for p in pts], color=colour, alpha=0.8)
    for k, (x, y) in enumerate(arena.light_positions):
        on = k == lit
        ax.plot([x], [y], marker="*", ms=14, color="gold" if on else "white", mec="k",
                label="lit light" if on else None)
    ax.set_aspect("equal")
    ax.set_xlim(-0.05, arena.cfg.width + 0.05)
    ax.set_ylim(-0.05, arena.cfg.height + 0.05)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def bump_points(rows: np.ndarray, log: dict) -> np.ndarray:
    """(k, 2) places of a trial's bumps: the path's poses (``rows``) at the
    ends of the actions a bump ended (``log``, its action log): where the
    robot stood once it had reversed."""
    ends = (log["start"] + log["duration"])[log["cause"] == "bump"]
    at = np.searchsorted(rows[:, 0], ends - 1e-9)
    at = at[(at < len(rows)) & np.isclose(rows[np.minimum(at, len(rows) - 1), 0], ends)]
    return rows[at, 1:3]


def plot_trajectory(path, out: Path, run: int = 0, trial=None) -> Path:
    """``out``: a PNG of run ``run``'s logged trial ``trial`` (default: the
    last logged), with its bumps marked where its actions were logged too."""
    with an.opened(path) as f:  # one open for all the reads
        name = an.name_of(f)
        if an.world_kind(f) != "arena":
            raise HistoryError(f"{name}: not a robot-arena history: no arena to draw")
        logged = an.trajectory_trials(f, run)
        if not logged:
            raise HistoryError(f"{name}: run {run} has no trajectories (set record.trajectory_every)")
        trial = logged[-1] if trial is None else int(trial)
        if trial not in logged:
            raise HistoryError(f"{name}: run {run} has no trajectory for trial {trial} (logged: {logged})")
        rows = an.trajectory(f, run, trial)
        log = an.action_log(f, run, trial) if trial in an.logged_trials(f, run, "action_logs") else None
        scenario = an.resolved_scenario(f)
        fired = an.fired_changes(f, run)
    if len(rows) == 0:
        raise HistoryError(f"{name}: the trajectory of run {run}, trial {trial} is empty")
    if "world" not in scenario:
        raise HistoryError(f"{name}: /scenario_resolved has no world")
    try:
        arena = arena_at(scenario, trial, fired)
    except ValidationError as exc:
        raise HistoryError(f"{name}: /scenario_resolved: {format_validation(exc, 'world')}") from None
    end = rows[-1, 1:3]
    lit = int(np.argmin([np.hypot(*(end - np.asarray(p))) for p in arena.light_positions]))
    fig = Figure(figsize=(7.0, 5.8), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    draw_arena(ax, arena, lit)
    ax.plot(rows[:, 1], rows[:, 2], color="tab:blue", lw=1.2, label="robot path")
    if log is not None:
        bumps = bump_points(rows, log)
        ax.plot(bumps[:, 0], bumps[:, 1], "x", color="tab:red", ms=5, label=f"bumps ({len(bumps)})")
    ax.plot(rows[0, 1], rows[0, 2], "o", color="tab:green", label="start")
    ax.plot(rows[-1, 1], rows[-1, 2], "s", color="tab:red", label=f"end ({rows[-1, 0]:.1f} s)")
    title = scenario.get("title") or Path(name).stem
    ax.set_title(f"{title}\nrun {run}, trial {trial}", fontsize=10)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.09), fontsize=8, ncol=3)  # below the arena, off the path
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    return out
