"""Figures of rule evolution from one run's birth log (``ncs-des plot --lineage``).

:func:`plot_muller` stacks the share of the living rule-base in each
hidden-node class over trials (a Muller plot of classes: area is share,
bands stacked from 0 hidden nodes up), with the scenario's changes marked.
:func:`plot_ancestry` draws the ancestry of the final rule-base's ``top``
fittest rules back to their founders: each rule is a point at its birth
trial, joined to its parent, coloured by its hidden nodes, the traced rules
circled and labelled with their ids; lines of descent that share an
ancestor merge there, and a traced rule that is another's ancestor sits on
its descendant's line.  Both are drawn like the other figures
(:mod:`.figures`: a Figure with an Agg canvas, never pyplot).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.collections import LineCollection

from .. import analysis as an
from ..errors import HistoryError
from .figures import finish, history_stem, mark_changes, new_axes, title_of


def plot_muller(path, out: Path, run: int = 0) -> Path:
    """The share of living rules in each hidden-node class after each trial of run ``run``."""
    counts = an.class_counts(path, run, by="hidden")
    share = counts.to_numpy(dtype=np.float64, copy=True)
    share /= np.maximum(share.sum(axis=1, keepdims=True), 1.0)
    with an.opened(path) as f:
        fig, ax = new_axes(title_of(f, path, f"hidden-node classes of the living rules, run {run}"),
                           "share of the rule-base")
        x = np.arange(1, len(share) + 1)
        colours = [f"C{i % 10}" for i in range(share.shape[1])]
        labels = [f"{h} hidden" for h in counts.columns]
        ax.stackplot(x, share.T, labels=labels, colors=colours, linewidth=0)
        mark_changes(ax, f, run)
    ax.set_ylim(0.0, 1.0)
    ax.set_xlim(1, max(len(share), 2))
    return finish(fig, ax, out, outside=True)


def ancestry_lines(genealogy, leaves) -> tuple[np.ndarray, np.ndarray]:
    """The union of the lines of ``leaves`` (ids) back to their founders:
    ``(ids, y)``, every ancestor once, with a height for drawing: leaves
    spread over 0 .. len - 1 in founder order, each ancestor at the mean
    height of the leaves that descend from it."""
    parent = genealogy["parent"]
    members: dict[int, list[int]] = {}
    order = sorted(leaves, key=lambda r: (int(genealogy.at[r, "founder"]), r))
    for y, leaf in enumerate(order):  # one walk per leaf, as long as its line
        rule = int(leaf)
        while True:
            members.setdefault(rule, []).append(y)
            up = int(parent.at[rule])
            if up < 0:
                break
            rule = up
    ids = np.array(sorted(members), dtype=np.int64)
    return ids, np.array([np.mean(members[i]) for i in ids.tolist()])


def plot_ancestry(path, out: Path, run: int = 0, top: int = 10) -> Path:
    """The ancestry of the ``top`` fittest rules of run ``run``'s last snapshot, back to their founders."""
    g = an.genealogy(path, run)
    snap = an.snapshots(path, run)
    if not snap:
        raise HistoryError(f"{an.name_of(path)}: run {run} has no population snapshots: no final rule-base to trace")
    final, fitness = snap["ids"][-1], snap["fitness"][-1]
    leaves = final[np.lexsort((final, -fitness))][:top].tolist()  # fittest first, ties by id
    ids, y = ancestry_lines(g, leaves)
    at = dict(zip(ids.tolist(), range(len(ids)), strict=True))
    x = g.loc[ids, "birth_trial"].to_numpy(dtype=np.float64)
    hidden = g.loc[ids, "hidden"].to_numpy()
    up = g.loc[ids, "parent"].to_numpy()
    joined = np.flatnonzero(up >= 0)
    segments = [((x[at[int(up[i])]], y[at[int(up[i])]]), (x[i], y[i])) for i in joined.tolist()]
    with an.opened(path) as f:
        fig, ax = new_axes(title_of(f, path, f"ancestry of the {len(leaves)} fittest final rules, run {run}"),
                           "line of descent")
        mark_changes(ax, f, run)
    levels = sorted(set(hidden.tolist()))
    colour = {h: f"C{h % 10}" for h in levels}
    ax.add_collection(LineCollection(segments, colors=[colour[int(hidden[i])] for i in joined.tolist()],
                                     linewidths=0.6))
    for h in levels:
        pick = hidden == h
        ax.scatter(x[pick], y[pick], s=4, color=colour[h], label=f"{h} hidden", zorder=3)
    founders = np.flatnonzero(up < 0)
    ax.scatter(x[founders], y[founders], s=30, marker="s", facecolors="none", edgecolors="k", label="founder", zorder=4)
    end = int(snap["trial"][-1])
    ends = np.array([at[r] for r in leaves])
    ax.hlines(y[ends], x[ends], end, colors="0.7", linewidths=0.6, zorder=1, label="alive to the snapshot")
    ax.scatter(x[ends], y[ends], s=24, facecolors="none", edgecolors="k", label=f"the {len(leaves)} fittest", zorder=4)
    for r, i in zip(leaves, ends.tolist(), strict=True):
        ax.annotate(f"{r}", (x[i], y[i]), xytext=(3, 3), textcoords="offset points", fontsize=6)
    ax.set_yticks([])
    ax.set_xlim(-0.01 * max(end, 1), end * 1.01 + 1)
    ax.set_ylim(-0.5, len(leaves) - 0.5)
    return finish(fig, ax, out, outside=True)


def plot_lineage(path, out_dir=None, run: int = 0, top: int = 10) -> list[Path]:
    """Both lineage figures of run ``run``: ``<stem>-muller-run<R>.png`` and ``<stem>-ancestry-run<R>.png``."""
    folder = Path(out_dir) if out_dir else Path(path).parent
    stem = history_stem(path)
    return [
        plot_muller(path, folder / f"{stem}-muller-run{run}.png", run),
        plot_ancestry(path, folder / f"{stem}-ancestry-run{run}.png", run, top),
    ]


__all__ = ["ancestry_lines", "plot_ancestry", "plot_lineage", "plot_muller"]
