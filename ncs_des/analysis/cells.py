"""What the final rule-base does in each cell of a maze (the paper's "spatial
heterogeneity" analysis).

:func:`ncs_des.analysis.rebuild.rebuild` turns a history file back into a
world and a learner whose population is one stored snapshot (with the
scenario's changes due by then applied to the world).  :func:`cell_report`
then asks, for every blank cell, which rules match there ([M]), which action
exploit mode would take (the scenario's own selection stage), which rules
advocate it ([A]) and how many connected hidden nodes those rules have.
:func:`format_grid` draws the answer as the maze::

    T       T       T       F       T
    ...
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import HistoryError
from ..kernel.outcomes import StepContext
from ..worlds.grid import FOOD, MOVE_NAMES, TREE, GridWorld
from .rebuild import rebuild


def maze_at(path, run: int = 0, snapshot: int = -1):
    """``(world, learner, trial)`` of a maze history's snapshot (see
    :func:`~ncs_des.analysis.rebuild.rebuild`); a history of another world is
    a :class:`HistoryError`."""
    world, learner, trial = rebuild(path, run, snapshot)
    if not isinstance(world, GridWorld):
        raise HistoryError(f"{path}: the world ({getattr(world, 'kind', type(world).__name__)!r}) is not a "
                           "grid maze: no cells to report")
    return world, learner, trial


def is_optimal(world, cell, action: int, distances=None) -> bool:
    """Whether ``action`` from blank ``cell`` lies on a shortest path to food:
    it steps onto food, or onto a blank cell one move closer to it."""
    if action is None or int(action) < 0:
        return False
    dist = world.distances() if distances is None else distances
    cell = tuple(cell)
    if cell not in dist:
        return False
    t = world.target(cell, action)
    if world.grid[t] == FOOD:
        return True
    return t != cell and dist.get(t) == dist[cell] - 1


def cell_report(world, learner) -> list[dict]:
    """Per blank cell: the exploit action of the rule-base and the size of the
    networks behind it.

    Keys: ``cell`` (row, col); ``action`` (-1 when no rule matches) and
    ``action_name``; ``match_size`` |[M]| and ``action_set_size`` |[A]|;
    ``mean_hidden``, the fitness-weighted mean connected hidden count over [A]
    (plain mean if [A]'s fitness is all zero; NaN if [A] is empty);
    ``fittest_hidden``, the hidden count of [A]'s fittest rule (None if
    empty); ``distance`` to food; ``optimal``, whether the action lies on a
    shortest path (:func:`is_optimal`)."""
    pop = learner.pop
    dist = world.distances()
    cells = list(world.blank_cells)
    inputs = np.stack([world.sensor(c) for c in cells]) if cells else np.empty((0, world.n_inputs))
    acts_all = learner.advocacy(None, inputs) if cells else np.empty((0, pop.size), dtype=np.int64)
    out = []
    for cell, acts in zip(cells, acts_all, strict=True):
        match = np.flatnonzero(acts >= 0)
        action = -1
        action_set = match[:0]
        if len(match):  # the exploit choice, as the scenario's selection stage makes it
            ctx = StepContext(explore=False)
            ctx.match, ctx.match_actions = match, acts[match]
            action = learner.stages.select_action(learner=learner, ctx=ctx)
            action_set = match[ctx.match_actions == action]
        f = pop.fitness[action_set]
        h = pop.hidden[action_set].astype(np.float64)
        if len(action_set) == 0:
            mean_hidden, fittest = math.nan, None
        else:
            mean_hidden = float((f * h).sum() / f.sum()) if f.sum() > 0 else float(h.mean())
            fittest = int(pop.hidden[action_set[int(f.argmax())]])
        out.append(
            {
                "cell": cell,
                "action": action,
                "action_name": MOVE_NAMES[action] if action >= 0 else "-",
                "match_size": int(len(match)),
                "action_set_size": int(len(action_set)),
                "mean_hidden": mean_hidden,
                "fittest_hidden": fittest,
                "distance": dist.get(cell),
                "optimal": is_optimal(world, cell, action, dist),
            }
        )
    return out


def _label(entry: dict) -> str:
    text = "- n/a" if entry["action"] < 0 else f"{entry['action_name']} {entry['mean_hidden']:.1f}"
    return text + ("" if entry["optimal"] else "*")


def format_grid(world, report) -> str:
    """The maze with each blank cell's exploit action and mean hidden count
    (``SE 2.9``; ``*``: not on a shortest path), a legend and a summary line."""
    by_cell = {tuple(e["cell"]): e for e in report}
    labels = {c: _label(e) for c, e in by_cell.items()}
    width = max([7] + [len(s) for s in labels.values()])
    lines = []
    R, C = world.grid.shape
    for r in range(R):
        row = []
        for c in range(C):
            v = int(world.grid[r, c])
            s = "T" if v == TREE else "F" if v == FOOD else labels.get((r, c), ".")
            row.append(s.ljust(width))
        lines.append(" ".join(row).rstrip())
    lines.append(
        "legend: T tree, F food; blank cells: exploit action and fitness-weighted mean "
        "connected hidden nodes of its action set [A]; * not on a shortest path; - no rule matches"
    )
    n = len(report)
    good = sum(bool(e["optimal"]) for e in report)
    mh = [e["mean_hidden"] for e in report if not math.isnan(e["mean_hidden"])]
    mean = f"{float(np.mean(mh)):.2f}" if mh else "n/a"
    frac = f"{good / n:.3f}" if n else "n/a"
    lines.append(f"optimal in {good}/{n} blank cells ({frac}); mean hidden nodes over cells {mean}")
    return "\n".join(lines)


__all__ = ["cell_report", "format_grid", "is_optimal", "maze_at"]
