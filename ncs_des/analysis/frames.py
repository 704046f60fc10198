"""A history as pandas tables: the trials of every run, and a snapshot's rule-base.

:func:`trials_frame` is the tidy form of ``runs/<i>/trials``: one row per
(run, trial), each per-trial name at the dtype it is stored with (``exploit``
stays int8).  :func:`rules` is one snapshot's rule-base, a row per rule, with
what the birth log adds (age in trials, GA generation, founder) and, in a
maze, what each rule does in each blank cell.
"""

from __future__ import annotations

import h5py
import numpy as np
import pandas as pd

from ..history.guarded import member, read_dataset, trial_arrays, trial_datasets
from ..history.reader import name_of, opened, run_group, run_indices, snapshot_index, snapshots, world_kind
from ..history.schema import BIRTHS
from .genealogy import genealogy


def trials_frame(path) -> pd.DataFrame:
    """Every run's per-trial datasets as one table: columns ``run``, ``trial``,
    then every other name of ``trials/`` (sorted) at its own dtype, then
    ``hidden_counts_<h>`` (rules with ``h`` connected hidden nodes) where
    the run has ``trial_arrays/hidden_counts``.  Runs of different lengths
    (a killed run) simply have fewer rows; nothing is padded."""
    parts = []
    with opened(path) as f:
        for r in run_indices(f):
            g = run_group(f, r)
            columns = {name: read_dataset(ds) for name, ds in sorted(trial_datasets(g).items())}
            counts = trial_arrays(g).get("hidden_counts")
            if counts is not None:
                counts = read_dataset(counts)
                columns.update({f"hidden_counts_{h}": counts[:, h] for h in range(counts.shape[1])})
            n = len(next(iter(columns.values()), ()))
            parts.append(pd.DataFrame({"run": np.full(n, r, dtype=np.int64), **columns}))
    if not parts:
        return pd.DataFrame({"run": np.zeros(0, dtype=np.int64), "trial": np.zeros(0, dtype=np.int64)})
    frame = pd.concat(parts, ignore_index=True)
    if "trial" in frame:
        frame.insert(1, "trial", frame.pop("trial"))
    return frame


def _cell_name(cell) -> str:
    return f"act_r{cell[0]}c{cell[1]}"


def rules(path, run: int = 0, snapshot: int = -1) -> pd.DataFrame:
    """The rule-base at snapshot ``snapshot`` (an index; negative from the end)
    of run ``run``, one row per rule in rule-base order, indexed by ``id``.

    Columns: ``row``, ``fitness``, ``mu``, ``psi``, ``omega``, ``hidden``,
    ``parent``, ``parent2``, ``birth_step`` and ``age_steps`` (decisions since
    its birth), the plugins' declared traits by name (``prediction``...); from
    the birth log, when the run kept one (else ``<NA>``):
    ``operator``, ``birth_trial``, ``age`` (trials done since its birth trial
    began), ``generation`` (its GA depth) and ``founder``.  In a maze it adds,
    for each blank cell ``(r, c)``, ``act_r<r>c<c>``: the action the rule
    advocates on that cell's input (-1: it does not match), and ``matched``:
    how many blank cells it matches.  The snapshot's ``trial`` and ``step``
    are in ``frame.attrs``."""
    with opened(path) as f:
        snaps = snapshots(f, run)
        k = snapshot_index(snaps, snapshot, run, name_of(f))
        trial, step = int(snaps["trial"][k]), int(snaps["step"][k])
        logged = member(run_group(f, run), BIRTHS, h5py.Group) is not None  # read the log once, in genealogy
        lineage = genealogy(f, run) if logged else None
        grid = world_kind(f) == "grid"
    ids = snaps["ids"][k]
    frame = pd.DataFrame(
        {
            "row": np.arange(len(ids)),
            **{name: snaps[name][k] for name in ("fitness", "mu", "psi", "omega", "hidden")},
            "parent": snaps["parents"][k][:, 0],
            "parent2": snaps["parents"][k][:, 1],
            "birth_step": snaps["birth"][k],
            "age_steps": step - snaps["birth"][k],
            **{key.partition("/")[2]: snaps[key][k] for key in snaps if key.startswith("traits/")},
        },
        index=pd.Index(ids, name="id"),
    )
    if lineage is not None:
        known = lineage.reindex(ids)
        frame["operator"] = known["operator"].to_numpy()
        frame["birth_trial"] = known["birth_trial"].astype("Int64").to_numpy()
        frame["age"] = (trial - known["birth_trial"]).astype("Int64").to_numpy()
        frame["generation"] = known["generation"].astype("Int64").to_numpy()
        frame["founder"] = known["founder"].astype("Int64").to_numpy()
    else:
        for column in ("operator", "birth_trial", "age", "generation", "founder"):
            frame[column] = pd.array([pd.NA] * len(ids), dtype="string" if column == "operator" else "Int64")
    if grid:
        frame = frame.join(advocacy(path, run, snapshot))
    frame.attrs.update(trial=trial, step=step, run=int(run), snapshot=k)
    return frame


def advocacy(path, run: int = 0, snapshot: int = -1) -> pd.DataFrame:
    """In a maze, what each rule of a snapshot does in each blank cell: one
    row per rule (indexed by ``id``), ``act_r<r>c<c>`` the action it advocates
    on that cell's input (-1: no match) -- the scenario's own representation
    and matching stages on the rebuilt rule-base -- and ``matched``, the
    blank cells it matches."""
    from .cells import maze_at  # lazy: builds a learner (runs, plugins), imported when asked for

    world, learner, _ = maze_at(path, run, snapshot)
    cells = list(world.blank_cells)
    acts = learner.advocacy(None, np.stack([world.sensor(c) for c in cells]))  # (cells, rules)
    out = pd.DataFrame(acts.T, columns=[_cell_name(c) for c in cells],
                       index=pd.Index(learner.pop.ids.copy(), name="id"))
    out["matched"] = (acts >= 0).sum(axis=0)
    return out


__all__ = ["advocacy", "rules", "trials_frame"]
