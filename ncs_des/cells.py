"""What the final rule-base does in each cell of a maze (the paper's "spatial
heterogeneity" analysis).

:func:`rebuild` turns a history file back into a world and a learner whose
population is one stored snapshot (with the scenario's changes due by then
applied to the world).  :func:`cell_report` then asks, for every blank cell,
which rules match there ([M]), which action exploit mode would take (largest
summed fitness over [M], as ``plugins/selection.py`` does), which rules
advocate it ([A]) and how many connected hidden nodes those rules have.
:func:`format_grid` draws the answer as the maze::

    T       T       T       F       T
    ...

Problems with the file are :class:`~ncs_des.errors.HistoryError` with one line
naming it (the CLI prints them as ``ncs-des: error: ...``).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from pydantic import ValidationError

from . import analysis
from .errors import HistoryError, ScenarioError
from .kernel.events import StepContext
from .worlds.grid import FOOD, MOVE_NAMES, TREE, map_path


def _base_dirs(path: Path, scenario_path: str) -> list[Path]:
    """Folders a relative map may be relative to: the original scenario's
    folder, and (when that path was itself relative, i.e. relative to a cwd we
    no longer know) the history file's folder."""
    sp = Path(scenario_path)
    dirs = [sp.parent]
    if not sp.is_absolute():
        dirs.append(path.parent / sp.parent)
    return dirs


def rebuild(path, run: int = 0, snapshot: int = -1):
    """``(world, learner, trial)`` of snapshot ``snapshot`` (an index into the
    run's snapshots; negative counts from the end) of run ``run``.

    The learner is built as the run built it (same scenario, plugins and
    seeds), then its population is overwritten with the snapshot; the world
    has every scenario change with ``at_trial < trial`` applied, in order (a change at
    ``at_trial == trial`` takes effect after the snapshot was taken).
    """
    from .runner import build_run
    from .scenario import Loaded, Scenario

    path = Path(path)
    with analysis._opened(path) as f:
        scenario_path = analysis._text(f.attrs.get("scenario_path", ""))
        snaps = analysis.snapshots(f, run)
        resolved = analysis.resolved_scenario(f)
        text = analysis.scenario_text(f)
    if not snaps:
        raise HistoryError(f"{path}: run {run} has no population snapshots")
    count = len(snaps["trial"])
    if not -count <= int(snapshot) < count:
        raise HistoryError(
            f"{path}: snapshot {snapshot} is out of range: run {run} has {count} "
            f"snapshot{'s' if count != 1 else ''} (indices 0..{count - 1}, or negative from the end)"
        )
    k = int(snapshot) % count
    trial = int(snaps["trial"][k])

    try:
        config = Scenario.model_validate(resolved)
    except ValidationError as exc:
        raise HistoryError(f"{path}: /scenario_resolved no longer validates: {exc.errors()[0]['msg']}") from None
    map_name = getattr(config.world, "map", None)
    bases = _base_dirs(path, scenario_path or "scenario.toml")
    base = bases[0]
    if map_name is not None:
        found = [b for b in bases if map_path(map_name, b).is_file()]
        if not found:
            raise HistoryError(
                f"{path}: cannot find the map {map_name!r} of the scenario "
                f"(looked in {', '.join(repr(str(b)) for b in bases)})"
            )
        base = found[0]
    # Loaded takes the scenario path and resolves maps against its folder
    loaded = Loaded(config, base / Path(scenario_path or "scenario.toml").name, text, [])
    try:
        world, _pm, learner = build_run(loaded, int(run))
        if not hasattr(world, "blank_cells"):
            raise HistoryError(f"{path}: the world ({config.world.kind!r}) is not a grid maze: no cells to report")
        for change in sorted(config.changes, key=lambda c: c.at_trial):
            if change.at_trial < trial:
                world.apply_change(change)
    except ScenarioError as exc:
        raise HistoryError(f"{path}: cannot rebuild the run: {exc}") from None

    pop = learner.pop
    if snaps["fitness"].shape[1] != pop.size:
        raise HistoryError(f"{path}: snapshot holds {snaps['fitness'].shape[1]} rules, the scenario {pop.size}")
    for name in ("fitness", "mu", "psi", "omega", "hidden", "ids", "parents", "birth"):
        getattr(pop, name)[...] = snaps[name][k]
    for name, view in pop.genes.items():
        key = f"genes/{name}"
        if key not in snaps:
            raise HistoryError(f"{path}: snapshot has no gene array {key!r}")
        view[...] = snaps[key][k]
    pop.next_id = int(pop.ids.max()) + 1 if pop.size else 0
    learner.step_count = int(snaps["step"][k])
    learner.cache.clear()
    return world, learner, trial


def target(world, cell, action: int):
    """The cell a move from ``cell`` lands on (``cell`` itself when blocked by a tree)."""
    return world._next[tuple(cell)][int(action)]


def is_optimal(world, cell, action: int, distances=None) -> bool:
    """Whether ``action`` from blank ``cell`` lies on a shortest path to food:
    it steps onto food, or onto a blank cell one move closer to it."""
    if action is None or int(action) < 0:
        return False
    dist = world.distances() if distances is None else distances
    cell = tuple(cell)
    if cell not in dist:
        return False
    t = target(world, cell, action)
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
    for cell, acts in zip(cells, acts_all):
        match = np.flatnonzero(acts >= 0)
        action = -1
        action_set = match[:0]
        if len(match):  # the exploit choice, as the scenario's selection stage makes it
            ctx = StepContext(explore=False)
            ctx.match, ctx.match_actions = match, acts[match]
            action = learner.select_action(ctx)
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
    if entry["action"] < 0:
        text = "- n/a"
    else:
        text = f"{entry['action_name']} {entry['mean_hidden']:.1f}"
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


__all__ = ["rebuild", "cell_report", "format_grid", "is_optimal", "target"]
