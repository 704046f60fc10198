"""The history format: names, dtypes and the version (docs/history.md is the user's page;
:mod:`.names` the units and description of every name).

A finished history is one HDF5 file, ``OUT.h5``.  A history being written
(or left by a killed run) is a folder, ``OUT.h5.partial/``, that the readers
read as the same layout::

    OUT.h5.partial/root.h5             the root attributes, /scenario, /scenario_resolved
    OUT.h5.partial/runs/<i>/run.json   the run's attributes from its start
    OUT.h5.partial/runs/<i>/seg-<t>.npz   the rows of trials t ..: trials/<name>, trial_arrays/<name>,
                                       trajectories/<trial>, action_logs/<trial>, births (one structured array of
                                       ncs_des.learner.births.BIRTH_DTYPE; before 2026-12-17 births/<field>),
                                       changes_fired (one structured array of FIRED_DTYPE, the changes applied
                                       during the segment's trials),
                                       and _segment = [first, next, steps so far], _origin (the run's
                                       index and seed as JSON text: writer.run_origin; not before 2026-12-20)
    OUT.h5.partial/runs/<i>/snap-<t>.npz  a snapshot after t trials
    OUT.h5.partial/runs/<i>/checkpoint.npz  the run's whole state at its last checkpoint
    OUT.h5.partial/runs/<i>/end.json   the run is complete: its final attributes

Layout of the file (``ncs_des.history.reader`` reads it; scripts rely on the names)::

    /                       attrs: format, format_version, ncs_des_version, versions, scenario_path, overrides,
                                   runs_planned,
                                   world_kind, goal_name, tick_seconds, actions_last, plugins (JSON: which plugin,
                                   package and version served each stage, and the observers),
                                   and the fresh world's optimum (optimal_steps / optimal_time),
                                   metadata (JSON: code, machine, times and command line; .metadata)
    /scenario               the scenario file's text (string dataset: attributes are limited to 64 KiB)
    /scenario_resolved      the validated scenario after --set, as JSON (every default and plugin parameter)
    /runs/<i>               attrs: run_index, seed_entropy, spawn_key, wall_seconds, trials_done,
                                   steps_total, complete, sim_time (ticks), sim_seconds,
                                   and the world's optimum at the run's end (optimal_steps / optimal_time),
                                   started, finished (UTC, ISO 8601)
    /runs/<i>/trials/<name> one entry per finished trial (kernel.trial.TrialStats.record), 1-D;
                                   trials/trial is the dimension scale of them all
    /runs/<i>/trial_arrays/<name>  per-trial arrays, (trials, ...): hidden_counts (trials, hidden_max + 1),
                                   and its dimension scales trial (a copy of trials/trial) and hidden (0 .. hidden_max)
    /runs/<i>/snapshots/    trial, step, fitness, mu, psi, omega, hidden, ids, parents, birth: (S, P[, 2])
    /runs/<i>/snapshots/genes/<name>   (S, P, ...) gene arrays of the representation
    /runs/<i>/trajectories/<trial>     robot arena: (n, 4) rows of (seconds into the trial, x, y,
                                   heading) at each event of that trial, every ``record.trajectory_every``
                                   trials (0: none) and the last trial, and of every trial with an action log
    /runs/<i>/action_logs/<trial>      (n, 8) rows, one per action of that trial, every ``record.actions_every``
                                   trials (0: none) and the last: start and duration (seconds into the trial),
                                   action chosen, action at its end, cause (an index into
                                   kernel.outcomes.CAUSE_CODES), reward, |[M]| and |[A]| when chosen
                                   (kernel.trial.ACTION_LOG_COLUMNS)
    /runs/<i>/births/<field>   one entry per rule ever written into the rule-base, in order
                                   (``record.births``; ncs_des.learner.births.BIRTH_DTYPE): id, parents (n, 2),
                                   operator (init, cover, ga or a plugin's name), trial, step, row,
                                   replaced_id, replaced_fitness (the rule it overwrote; -1 and NaN for none),
                                   and its fitness, hidden, mu, psi and omega as it entered
    /runs/<i>/changes_fired/<field>   one entry per scenario change the run applied, in the order it applied
                                   them (FIRED_DTYPE): index (in [[changes]]), trial (the trial it fired in),
                                   time (simulated seconds since the run began); absent in a run that applied
                                   none, and in a history written before it was recorded (before 2026-12-25)

Worlds whose actions last (``actions_last``, the robot arena) add to
``trials/``: ``time_to_goal`` (simulated seconds), ``reached`` (1 if the goal
ended the trial), ``bumps``, ``timeouts``, ``drops``, ``samples``,
``actions``; a robot over the link (world kind ``robot``) adds ``overruns``
and ``stale_samples``.

Every dataset has ``units`` and ``description`` attributes (:mod:`.names`).
``trials/trial`` is a dimension scale (HDF5's, as netCDF-4 reads them) that
every dataset of ``trials/`` is attached to; ``trial_arrays/`` has a copy of
it as its own ``trial`` scale, and ``hidden`` (0 .. hidden_max) scales the
columns of ``hidden_counts``, so ``xarray.open_dataset(path,
group="runs/0/trials", engine="h5netcdf")`` has a named ``trial`` dimension.

Format versions: 1 (no world_kind / tick_seconds / actions_last / plugins
attributes; plugin parameters still in ``[learner]``), 2 (no birth log, no
units, descriptions or dimension scales), 3 (this layout).
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

FORMAT = "ncs-des-history"
FORMAT_VERSION = 3
#: versions this code reads
READABLE_VERSIONS = (1, 2, 3)

#: dtypes of the per-trial datasets (anything else a record holds is float64)
TRIAL_DTYPES = {
    "trial": np.int64,
    "steps": np.int64,
    "exploit": np.int8,
    "covers": np.int64,
    "ga_events": np.int64,
    "start_time": np.int64,
    "duration": np.int64,
    "hidden_counts": np.int64,  # (trials, hidden_max + 1): rules with h connected hidden nodes
    "reached": np.int8,
    "bumps": np.int64,
    "timeouts": np.int64,
    "drops": np.int64,
    "samples": np.int64,
    "actions": np.int64,
    "overruns": np.int64,
    "stale_samples": np.int64,
}

#: per-trial record entries kept for some trials only, each in its own group: record key -> group
LOGGED = {"trajectory": "trajectories", "action_log": "action_logs"}
#: the dimension scales of trial_arrays/ (not per-trial arrays): the trial index and the hidden-node count
COORDINATES = ("trial", "hidden")
#: the group of the birth log (ncs_des.learner.births): one entry per rule written, a dataset per field
BIRTHS = "births"
#: the group of the record of the scenario changes a run applied: one entry per change fired, a dataset per field
CHANGES_FIRED = "changes_fired"
#: a change fired: its index in [[changes]], the trial it fired in, and when (simulated seconds since the run began)
FIRED_DTYPE = np.dtype([("index", np.int64), ("trial", np.int64), ("time", np.float64)])
#: the logs kept as one structured array per segment, a dataset per field in OUT.h5
FIELD_LOGS = (BIRTHS, CHANGES_FIRED)

STRING = h5py.string_dtype("utf-8")

PARTIAL_SUFFIX = ".partial"
ROOT_FILE = "root.h5"
RUN_FILE = "run.json"
END_FILE = "end.json"
CHECKPOINT_FILE = "checkpoint.npz"


def partial_path(out) -> Path:
    """The folder a history ``out`` is written in until it is complete."""
    out = Path(out)
    return out.with_name(out.name + PARTIAL_SUFFIX)


def run_folder(partial, index: int) -> Path:
    return Path(partial) / "runs" / str(int(index))


def where_in(partial: Path, path: Path) -> str:
    """How errors name a file of a partial folder: ``OUT.h5.partial: runs/0/run.json``."""
    return f"{partial}: {path.relative_to(partial)}"
