"""Rule genealogy from a run's birth log (``runs/<i>/births``): who descends
from whom, and who was alive when.

:func:`genealogy` is the table everything else reads: one row per rule ever
written, indexed by ``id``.  Lines of descent follow ``parent``, the rule the
offspring was copied from (the built-in GA's only parent); a second parent,
which a crossover plugin may log, is kept as ``parent2`` and not followed.
A rule is *alive after trial t* if it was born during trial t or before
(``birth_trial <= t``) and not replaced by then (``death_trial > t``, or
never): the rule-base a snapshot taken after ``t + 1`` trials holds.

Every function takes a history (a path or an open file) and a run index, and
raises :class:`~ncs_des.errors.HistoryError` for a run without a birth log
(``record.births = false``, or a history older than format 3)::

    from ncs_des import analysis as an
    g = an.genealogy("woods1.h5", run=0)
    g[g.alive].groupby("hidden").lifetime_so_far.median()
    an.founders("woods1.h5", run=0)          # the initial rules today's rules descend from
"""

from __future__ import annotations

from typing import cast

import numpy as np
import pandas as pd

from ..errors import HistoryError
from ..history.guarded import attribute
from ..history.reader import births, name_of, opened, run_group

NO_ID = -1


def _positions(ids: np.ndarray, wanted: np.ndarray) -> np.ndarray:
    """The position in ``ids`` (sorted) of each of ``wanted``; -1 for ``NO_ID`` or an id not there."""
    pos = np.searchsorted(ids, wanted)
    pos = np.minimum(pos, len(ids) - 1)
    return np.where((wanted != NO_ID) & (ids[pos] == wanted), pos, -1)


def climb(parent: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(root, depth)`` of each node of a forest given as ``parent``
    positions (-1: a root): the root its chain of parents ends at, and the
    number of steps to it.  Pointer jumping: O(n log depth), no loop over nodes."""
    n = len(parent)
    up = parent.copy()
    root = np.where(parent < 0, np.arange(n), parent)
    depth = (parent >= 0).astype(np.int64)
    while (up >= 0).any():
        has = np.flatnonzero(up >= 0)
        via = up[has]
        depth[has] += depth[via]  # right-hand sides read the arrays before this pass
        root[has] = root[via]
        up[has] = up[via]
    return root, depth


def genealogy(path, run: int = 0) -> pd.DataFrame:
    """One row per rule ever written in run ``run``, indexed by ``id``, in the order they were written.

    Columns: ``operator`` (``init``, ``cover``, ``ga`` or a plugin's name),
    ``parent`` and ``parent2`` (ids, -1 for none), ``founder`` (the id its
    line of parents ends at: an ``init`` or ``cover`` rule, itself for one),
    ``generation`` (parents back to the founder: GA generations),
    ``birth_trial``, ``birth_step``, ``row`` (of the rule-base it took),
    ``death_trial`` and ``death_step`` (when it was replaced; ``<NA>``: alive
    at the end), ``lifetime`` (trials from birth to death, ``<NA>`` for a rule
    still alive), ``lifetime_so_far`` (to its death or the run's end), ``alive``
    (at the run's end), ``replaced_by`` (the id that took its row), and as it
    entered: ``fitness``, ``hidden``, ``mu``, ``psi``, ``omega``; and
    ``death_fitness`` (its fitness when it was replaced).
    """
    with opened(path) as f:
        b = births(f, run)
        if not b:
            raise HistoryError(f"{name_of(f)}: run {run} has no birth log (record.births was false, or the "
                               "history predates format 3)")
        done = attribute(run_group(f, run), "trials_done", int, 0)
        name = name_of(f)
    ids = b["id"]
    if len(ids) > 1 and not (np.diff(ids) > 0).all():
        raise HistoryError(f"{name}: run {run}'s birth log ids are not increasing (the file is damaged)")
    parent = _positions(ids, b["parents"][:, 0])
    root, depth = climb(parent)
    died = _positions(ids, b["replaced_id"])  # the rule each birth replaced
    if ((b["replaced_id"] != NO_ID) & (died < 0)).any():
        raise HistoryError(f"{name}: run {run}'s birth log names a replaced rule it has no "
                           "birth of (the file is damaged)")
    n = len(ids)
    death_trial = np.full(n, -1, dtype=np.int64)
    death_step, replaced_by, death_fitness = death_trial.copy(), death_trial.copy(), np.full(n, np.nan)
    killed = np.flatnonzero(died >= 0)
    death_trial[died[killed]], death_step[died[killed]] = b["trial"][killed], b["step"][killed]
    replaced_by[died[killed]], death_fitness[died[killed]] = ids[killed], b["replaced_fitness"][killed]
    alive = death_trial < 0
    lifetime = np.where(alive, done, death_trial) - b["trial"]
    frame = pd.DataFrame(
        {
            "operator": pd.Categorical(b["operator"]),
            "parent": b["parents"][:, 0],
            "parent2": b["parents"][:, 1],
            "founder": ids[root],
            "generation": depth,
            "birth_trial": b["trial"],
            "birth_step": b["step"],
            "row": b["row"],
            "death_trial": pd.arrays.IntegerArray(death_trial, alive.copy()),  # <NA> where alive
            "death_step": pd.arrays.IntegerArray(death_step, alive.copy()),
            "lifetime": pd.arrays.IntegerArray(lifetime, alive.copy()),
            "lifetime_so_far": lifetime,
            "alive": alive,
            "replaced_by": replaced_by,
            "fitness": b["fitness"],
            "hidden": b["hidden"],
            "mu": b["mu"],
            "psi": b["psi"],
            "omega": b["omega"],
            "death_fitness": death_fitness,
        },
        index=pd.Index(ids, name="id"),
    )
    frame.attrs["trials_done"] = done
    return frame


def alive_after(g: pd.DataFrame, trial: int | None = None) -> np.ndarray:
    """Which rules of genealogy ``g`` were alive after ``trial`` (None: the run's end), a boolean array."""
    if trial is None:
        return g["alive"].to_numpy()
    death = g["death_trial"].to_numpy(dtype=np.float64, na_value=np.inf)
    return (g["birth_trial"].to_numpy() <= trial) & (death > trial)


def ancestry(path, run: int, rule_id: int) -> pd.DataFrame:
    """The line of ``rule_id``: its genealogy row, its parent's, ... back to its
    founder, in that order (``generation`` falls by one each row)."""
    g = genealogy(path, run)
    if rule_id not in g.index:
        raise HistoryError(f"{name_of(path)}: run {run} has no rule {rule_id} (ids 0..{g.index.max()})")
    ids, parent = g.index.to_numpy(), g["parent"].to_numpy()
    line = [int(rule_id)]
    at = int(np.searchsorted(ids, rule_id))
    while parent[at] != NO_ID:  # one step per generation of this one rule
        line.append(int(parent[at]))
        at = int(np.searchsorted(ids, parent[at]))
    return g.loc[line]


def descendants(path, run: int, rule_id: int) -> pd.DataFrame:
    """Every rule whose line passes through ``rule_id`` (not itself), in id
    order, with ``generations``: how many generations after ``rule_id``."""
    g = genealogy(path, run)
    if rule_id not in g.index:
        raise HistoryError(f"{name_of(path)}: run {run} has no rule {rule_id} (ids 0..{g.index.max()})")
    ids = g.index.to_numpy()
    parent = _positions(ids, g["parent"].to_numpy())
    order = np.argsort(parent, kind="stable")  # children grouped by parent position
    first = np.searchsorted(parent[order], np.arange(len(ids) + 1))
    found, frontier = [], np.array([np.searchsorted(ids, rule_id)])
    while len(frontier):  # one pass per generation, each over that generation's children at once
        counts = first[frontier + 1] - first[frontier]
        starts = np.repeat(first[frontier] - np.cumsum(counts) + counts, counts)
        frontier = order[starts + np.arange(counts.sum())]
        found.append(frontier)
    rows = np.sort(np.concatenate(found))
    out = g.iloc[rows].copy()
    out["generations"] = out["generation"] - int(cast(int, g.at[rule_id, "generation"]))
    return out


def founders(path, run: int = 0, trial: int | None = None) -> pd.DataFrame:
    """The founders (``init`` or ``cover`` rules) that the rules alive after
    ``trial`` (None: the run's end) descend from, indexed by founder id, most
    descendants first: ``alive`` (descendants alive then, itself included),
    ``operator``, ``birth_trial``, ``hidden``, and ``alive_hidden`` (the mean
    hidden count of those descendants)."""
    g = genealogy(path, run)
    living = g[alive_after(g, trial)]
    counts = living.groupby("founder").agg(alive=("founder", "size"), alive_hidden=("hidden", "mean"))
    out = counts.join(g[["operator", "birth_trial", "hidden"]], how="left")
    out.index.name = "founder"
    return out.sort_values(["alive", "founder"], ascending=[False, True], kind="stable")[
        ["alive", "operator", "birth_trial", "hidden", "alive_hidden"]
    ]


def class_counts(path, run: int = 0, by: str = "hidden") -> pd.DataFrame:
    """Rules alive after each trial per class of genealogy column ``by``
    (``hidden``, ``operator``, ``founder``... : a rule's class is fixed at its
    birth), indexed by ``trial``: the data of a Muller plot.  With ``by =
    "hidden"`` this is ``trial_arrays/hidden_counts`` rebuilt from the births."""
    g = genealogy(path, run)
    if by not in g.columns or by in ("alive", "death_trial", "death_step", "lifetime", "lifetime_so_far",
                                     "replaced_by"):
        fixed = ", ".join(c for c in g.columns if c not in ("alive", "lifetime", "lifetime_so_far"))
        raise HistoryError(f"{name_of(path)}: cannot count rules by {by!r}: expected a column fixed at birth "
                           f"({fixed})")
    done = g.attrs["trials_done"]
    codes, classes = pd.factorize(g[by], sort=True)
    delta = np.zeros((done + 1, len(classes)), dtype=np.int64)
    np.add.at(delta, (np.minimum(g["birth_trial"].to_numpy(), done), codes), 1)
    dead = ~g["alive"].to_numpy()
    np.add.at(delta, (g["death_trial"].to_numpy(dtype=np.int64, na_value=0)[dead], codes[dead]), -1)
    counts = np.cumsum(delta, axis=0)[:done]
    return pd.DataFrame(counts, index=pd.RangeIndex(done, name="trial"), columns=pd.Index(classes, name=by))


__all__ = ["alive_after", "ancestry", "class_counts", "climb", "descendants", "founders", "genealogy"]
