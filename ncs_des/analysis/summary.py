"""Headline numbers of a history, and their one-screen text (``ncs-des summary``)."""

from __future__ import annotations

import math

import h5py
import numpy as np

from ..history.reader import actions_last, attribute, change_trials, opened, run_groups, series, tick_seconds, trials
from .metrics import mean_over_runs, moving_average, run_mean_moving_average

LAST_LEARNING_TRIALS = 1000  # window of learning trials behind summary()["mean_match_size"]
SUMMARY_WINDOW = 50  # the paper's moving-average window for steps to food


def _mean(values) -> float:
    """Mean of the finite values, NaN if there are none (no warning)."""
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    return float(v.mean()) if v.size else math.nan


def _run_summary(g: h5py.Group) -> dict[str, float]:
    """One run's contributions to ``summary`` (NaN where the run has no such trials)."""
    steps, exploit, mu, match = (series(g, n) for n in ("steps", "exploit", "mean_mu", "mean_match_size"))
    n = min(len(steps), len(exploit))
    learning = np.flatnonzero(exploit[:n] == 0)
    ma = moving_average(steps[:n], SUMMARY_WINDOW)
    return {
        "exploit_steps": _mean(steps[:n][exploit[:n] == 1]),
        "learning_steps_ma50": float(ma[learning[-1]]) if learning.size else math.nan,
        "final_mean_mu": float(mu[-1]) if mu.size else math.nan,
        "first_mean_mu": float(mu[0]) if mu.size else math.nan,
        "mean_match_size": _mean(match[learning[-LAST_LEARNING_TRIALS:]]) if learning.size else math.nan,
        # the windows as this run fills them: a moving average at trial t spans at most t + 1 trials
        "steps_window": min(SUMMARY_WINDOW, int(learning[-1]) + 1) if learning.size else 0,
        "match_window": min(LAST_LEARNING_TRIALS, learning.size),
    }


#: what a world's trials end at, by kind, for a history that does not say (written before ``goal_name``)
GOAL_NAMES = {"": "food", "grid": "food"}


def goal_name(f) -> str:
    """The name of the world's goal (``World.goal_name``, stored as the root attribute ``goal_name``);
    for an older history "food" in a grid world, else "goal"."""
    kind = attribute(f, "world_kind", str, "")
    return attribute(f, "goal_name", str, None) or GOAL_NAMES.get(kind, "goal")


def per_run(path) -> list[dict[str, float]]:
    """Each run's headline figures (NaN where a run has none): for every world
    ``final_mean_mu`` and ``final_mean_hidden`` (after its last trial); for a
    maze ``exploit_steps`` and ``learning_steps_ma50`` (as :func:`summary`)
    and ``exploit_reached`` (the share of exploit trials paid a reward: in a
    Gymnasium world those reaching the goal, in a maze all);
    for a world whose actions last ``time_last`` (mean time to goal over the
    last :data:`ARENA_WINDOW` trials) and ``reached_last`` (the share of those
    that reached the goal)."""
    with opened(path) as f:
        arena = actions_last(f)
        out = []
        for _, g in run_groups(f):
            r = _run_summary(g)
            hidden = series(g, "mean_hidden")
            row = {"final_mean_mu": r["final_mean_mu"],
                   "final_mean_hidden": float(hidden[-1]) if hidden.size else math.nan}
            if arena:
                row["time_last"] = _mean(series(g, "time_to_goal")[-ARENA_WINDOW:])
                row["reached_last"] = _mean(series(g, "reached")[-ARENA_WINDOW:])
            else:
                row["exploit_steps"], row["learning_steps_ma50"] = r["exploit_steps"], r["learning_steps_ma50"]
                reward, exploit = series(g, "reward"), series(g, "exploit")
                n = min(len(reward), len(exploit))
                paid = reward[:n][exploit[:n] == 1] > 0
                row["exploit_reached"] = _mean(paid) if paid.size else math.nan
            out.append(row)
    return out


def summary(path) -> dict:
    """Headline numbers of a history, averaged over runs (what the CLI prints after a run).

    ``exploit_steps``: mean steps to food (per episode, in a Gymnasium world) over the exploit trials;
    ``learning_steps_ma50``: the 50-trial moving average of steps at the last
    learning trial; ``final_mean_mu`` / ``first_mean_mu``: mean mutation rate
    after the last / first trial; ``mean_match_size``: mean [M] size over the
    last 1000 learning trials.  Each is the mean over the runs that have it.
    ``world_kind``: the world's ``kind`` ("" in a history that does not say);
    ``goal_name``: what its trials end at (:func:`goal_name`, e.g. "food");
    ``steps_window`` / ``match_window``: the windows those two averages
    actually span (50 and 1000 capped at what the longest run has; 0: none).
    """
    with opened(path) as f:  # one open for all the reads below (a partial history is assembled at every open)
        groups = [g for _, g in run_groups(f)]
        per_run = [_run_summary(g) for g in groups]
        done = [attribute(g, "trials_done", int, len(series(g, "steps"))) for g in groups]
        optimal = [v for g in groups if (v := attribute(g, "optimal_steps", float)) is not None]
        out = {
            "runs": len(groups),
            "trials": max(done, default=0),
            "complete_runs": sum(attribute(g, "complete", bool, False) for g in groups),
            "optimal_steps": optimal[0] if optimal else math.nan,
            "world_kind": attribute(f, "world_kind", str, ""),
            "goal_name": goal_name(f),
        }
        keys = ("exploit_steps", "learning_steps_ma50", "final_mean_mu", "first_mean_mu", "mean_match_size")
        out.update({k: _mean([r[k] for r in per_run]) for k in keys})
        out.update({k: max((r[k] for r in per_run), default=0) for k in ("steps_window", "match_window")})
        if actions_last(f):
            out["arena"] = arena_summary(f)
            out["changes"] = [
                change_response(f, t, name="time_to_goal", window=ARENA_WINDOW, margin=None)
                for t in sorted(set(change_trials(f)))
            ]
        else:
            out["changes"] = [change_response(f, t) for t in sorted(set(change_trials(f)))]
    return out


#: trials averaged for the arena's headline numbers (robot runs are a few hundred trials)
ARENA_WINDOW = 20


def arena_summary(path) -> dict:
    """Headline numbers of a robot-arena history (means over runs).

    ``time_first`` / ``time_last``: mean time to goal (simulated seconds) over
    the first and the last :data:`ARENA_WINDOW` trials; ``optimal_time``: the
    scripted controller's; ``bumps`` / ``timeouts`` per trial over the last
    window; ``reached``: share of all trials that ended at the goal;
    ``mean_hidden``: after the last trial; ``speedup``: simulated seconds per
    wall-clock second of the whole run (``sim_time`` / ``wall_seconds``); ``window``: the
    trials those windows span (:data:`ARENA_WINDOW`, or fewer in a shorter run)."""
    with opened(path) as f:  # one open for all the reads below
        optimal = attribute(f, "optimal_time", float, math.nan)
        tick = tick_seconds(f)
        times = [(attribute(g, "sim_time", int), attribute(g, "wall_seconds", float)) for _, g in run_groups(f)]
        speedups = [sim * tick / wall for sim, wall in times if sim is not None and wall is not None and wall > 0]
        w = min(ARENA_WINDOW, max(1, trials(f, "time_to_goal").shape[1]))  # the window a shorter run fills

        def last(name):
            return _mean(np.nanmean(trials(f, name)[:, -w:], axis=1))

        return {
            "optimal_time": optimal,
            "time_first": _mean(np.nanmean(trials(f, "time_to_goal")[:, :w], axis=1)),
            "time_last": last("time_to_goal"),
            "bumps": last("bumps"),
            "timeouts": last("timeouts"),
            "reached": _mean(trials(f, "reached")),
            "mean_hidden": _mean(trials(f, "mean_hidden")[:, -1]),
            "speedup": _mean(speedups),
            "window": w,
        }


#: a change counts as recovered from when the run-mean moving average of steps
#: is back within this many steps of its value just before the change
RECOVERY_MARGIN = 0.5


def change_response(
    path, trial: int, window: int = SUMMARY_WINDOW, horizon: int = 5000, name: str = "steps", margin=RECOVERY_MARGIN
) -> dict:
    """How the runs answered a change applied before ``trial`` (means over runs).

    ``steps_before``: the moving average of steps at the last trial before the
    change; ``steps_peak`` / ``peak_trial``: its highest value within
    ``horizon`` trials after; ``recovered_trial``: the first later trial at
    which it is back within :data:`RECOVERY_MARGIN` of ``steps_before`` (None
    if not within the horizon); ``mu_before``, ``mu_peak`` / ``mu_peak_trial``:
    the same for the mean mutation rate (no smoothing).  ``name`` picks the
    performance measure (the arena: ``time_to_goal``); ``margin=None`` counts
    "back" as within 25% of the value before."""
    _, steps = run_mean_moving_average(path, name, window)
    mu = mean_over_runs(trials(path, "mean_mu"))
    end = min(len(steps), trial + horizon)
    out = {"trial": trial, "measure": name, "within": "25%" if margin is None else margin, "steps_before": math.nan,
           "steps_peak": math.nan, "peak_trial": None,
           "recovered_trial": None, "mu_before": math.nan, "mu_peak": math.nan, "mu_peak_trial": None}
    if trial < 1 or trial >= end:
        return out
    after = steps[trial:end]
    peak = _peak(after)
    if peak is not None:
        out.update(steps_before=float(steps[trial - 1]), steps_peak=float(after[peak]), peak_trial=trial + peak)
        allowance = 0.25 * steps[trial - 1] if margin is None else margin
        back = np.flatnonzero(after[peak:] <= steps[trial - 1] + allowance)
        if len(back):
            out["recovered_trial"] = trial + peak + int(back[0])
    mu_after = mu[trial:end]
    mu_peak = _peak(mu_after)
    if mu_peak is not None:
        out.update(mu_before=float(mu[trial - 1]), mu_peak=float(mu_after[mu_peak]), mu_peak_trial=trial + mu_peak)
    return out


def _peak(values: np.ndarray) -> int | None:
    """Index of the largest value, ignoring NaN; None if there is none (no run has data there)."""
    return int(np.nanargmax(values)) if (~np.isnan(values)).any() else None


def _num(value, fmt: str = ".2f") -> str:
    value = math.nan if value is None else float(value)
    return "n/a" if math.isnan(value) else format(value, fmt)


def _format_arena(a: dict) -> str:
    w = a.get("window", ARENA_WINDOW)
    return (
        f"time to goal: first {w} trials {_num(a['time_first'], '.1f')} s, last {w} trials "
        f"{_num(a['time_last'], '.1f')} s, scripted optimum {_num(a['optimal_time'], '.1f')} s; "
        f"last {w}: {_num(a['bumps'])} bumps, {_num(a['timeouts'])} time-outs per trial; "
        f"goal reached in {_num(100 * a['reached'], '.0f')}% of trials; mean hidden nodes {_num(a['mean_hidden'])}; "
        f"{_num(a['speedup'], '.0f')}x real time"
    )


def format_summary(summary: dict) -> str:
    """A few lines for people: runs, steps to food against the optimum (or the
    arena's time to goal), mu, [M] size."""
    s = summary
    if "arena" in s:
        performance = _format_arena(s["arena"])
    else:
        measure = ("steps per episode" if s.get("world_kind") == "gymnasium"
                   else f"steps to {s.get('goal_name', 'food')}")
        window = s.get("steps_window", SUMMARY_WINDOW)
        performance = (
            f"{measure}: learning {_num(s.get('learning_steps_ma50'))} "
            + (f"({window}-trial moving average at the last learning trial), " if window else "(no learning trials), ")
            + f"exploit {_num(s.get('exploit_steps'))}, optimum {_num(s.get('optimal_steps'), '.3f')}"
        )
    runs, matched = s.get("runs", 0), s.get("match_window", LAST_LEARNING_TRIALS)
    return "\n".join(
        [
            f"runs: {runs} ({s.get('complete_runs', 0)} complete), trials: {s.get('trials', 0)}",
            performance,
            f"mean mu: first trial {_num(s.get('first_mean_mu'), '.3f')}, "
            f"last trial {_num(s.get('final_mean_mu'), '.3f')}",
            f"mean [M] size: {_num(s.get('mean_match_size'), '.1f')} "
            + (f"(last {plural(matched, 'learning trial')})" if matched else "(no learning trials)"),
        ]
        + [_format_change(c) for c in s.get("changes", [])]
    )


def plural(n: int, noun: str) -> str:
    """``1 learning trial``, ``2 learning trials``."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def _format_change(c: dict) -> str:
    recovered = c["recovered_trial"]
    return (
        f"change at trial {c['trial']}: {c.get('measure', 'steps')} {_num(c['steps_before'])} before, "
        f"peak {_num(c['steps_peak'])} "
        f"at trial {c['peak_trial']}, back within {c.get('within', RECOVERY_MARGIN)} by trial "
        f"{recovered if recovered is not None else 'n/a'}; mean mu {_num(c['mu_before'], '.4f')} before, "
        f"peak {_num(c['mu_peak'], '.4f')} at trial {c['mu_peak_trial']}"
    )
