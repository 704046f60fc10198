"""Analysis of run histories: read them back (re-exported from
:mod:`ncs_des.history.reader`), the paper's curves (``metrics``), headline
numbers (``summary``), a run brought back from a snapshot (``rebuild``) and
the spatial-heterogeneity analysis of a maze (``cells``)::

    from ncs_des import analysis as an
    steps = an.trials("woods1.h5", "steps")           # (runs, trials)
    curve = an.moving_average(steps, 50).mean(axis=0)  # the paper's curve
"""

from ..history.reader import (
    action_log,
    actions_last,
    births,
    change_trials,
    hidden_distribution,
    logged_trials,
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
from .metrics import mean_over_runs, moving_average, run_mean_moving_average
from .summary import arena_summary, change_response, format_summary, summary

__all__ = [
    "action_log", "actions_last", "arena_summary", "births", "change_response", "change_trials", "format_summary", "hidden_distribution",
    "logged_trials", "mean_over_runs", "name_of", "moving_average", "open_history", "opened", "plugins_used", "resolved_scenario",
    "run_indices", "run_mean_moving_average", "scenario_path", "scenario_text", "snapshots", "summary",
    "tick_seconds", "trajectory", "trajectory_trials", "trial_names", "trials", "world_kind",
]
