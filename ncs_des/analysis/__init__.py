"""Analysis of run histories: read them back (re-exported from
:mod:`ncs_des.history.reader`), the paper's curves (``metrics``), headline
numbers (``summary``), a run brought back from a snapshot (``rebuild``) and
the spatial-heterogeneity analysis of a maze (``cells``), and pandas
tables: the trials of every run and a snapshot's rules (``frames``), the
genealogy of every rule from the birth log (``genealogy``)::

    from ncs_des import analysis as an
    steps = an.trials("woods1.h5", "steps")           # (runs, trials)
    curve = an.moving_average(steps, 50).mean(axis=0)  # the paper's curve
    table = an.trials_frame("woods1.h5")               # run, trial, steps, exploit ...
    lineage = an.genealogy("woods1.h5", run=0)         # one row per rule ever
"""

from ..history.reader import (
    action_log,
    actions_last,
    births,
    change_trials,
    changes_fired,
    fired_changes,
    hidden_distribution,
    logged_trials,
    metadata,
    name_of,
    open_history,
    opened,
    plugins_used,
    resolved_scenario,
    run_indices,
    scenario_path,
    scenario_text,
    snapshots,
    tick_seconds,
    trajectory,
    trajectory_trials,
    trial_names,
    trials,
    world_kind,
)
from .frames import advocacy, rules, trials_frame
from .genealogy import alive_after, ancestry, class_counts, descendants, founders, genealogy
from .metrics import mean_over_runs, moving_average, run_mean_moving_average
from .summary import arena_summary, change_response, format_summary, summary

__all__ = [
    "advocacy", "alive_after", "ancestry", "class_counts", "descendants", "founders", "genealogy", "rules",
    "trials_frame",
    "action_log", "actions_last", "arena_summary", "births", "change_response", "change_trials", "changes_fired",
    "fired_changes", "format_summary",
    "hidden_distribution", "logged_trials", "mean_over_runs", "metadata", "name_of", "moving_average", "open_history",
    "opened",
    "plugins_used", "resolved_scenario", "run_indices", "run_mean_moving_average", "scenario_path", "scenario_text",
    "snapshots", "summary", "tick_seconds", "trajectory", "trajectory_trials", "trial_names", "trials", "world_kind",
]
