"""Figures of a history in the style of Wilson (1994) and Hurst & Bull (PNG files).

Steps to food is the paper's performance measure: the 50-trial trailing moving
average of ``steps``, averaged over runs (faint lines: the individual runs).
The y axis is linear, from 0 to ``max(30, 1.2 * the 90th percentile of the
averaged curve)``.  Early in a run the moving average can be hundreds of steps
(the learner has not found the food yet), which on a full-height axis would
flatten the part that matters (3 steps against 1.7).  With this top a random
walk (~27 steps in Woods1) always fits, the early transient (the worst 10% of
the curve) may run off the top, and a learner that never learns still gets an
axis tall enough to show it.  (The 99th percentile was tried and kept the
transient on the axis whenever it lasted more than 1% of the run.)

Points above the top of the y axis are marked on it (triangles, with their
count and highest value in the legend), so a clipped curve says so.

The exploit phase (GA off, deterministic selection) is shaded and labelled;
non-stationary changes are dotted vertical lines.  The x axis is the trial's
index from 0, as ``ncs-des trials`` and ``plot --trajectory`` number trials,
so a change ``at_trial = k`` (applied before trial k) sits at x = k - 0.5, and
a change ``at_time`` before the trial it fired in (the median over the runs of a
figure of all runs).
A moving average's title gives the window it spans (50, or the run's length
when shorter).

Figures are drawn on a :class:`~matplotlib.figure.Figure` with an explicit
Agg canvas, never through ``pyplot``: rendering works headless and importing
this module does not switch the backend of an interactive session.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from .. import analysis as an
from ..analysis.summary import goal_name
from ..errors import OutputError
from ..history.reader import attribute

STEPS_FLOOR = 30.0  # lowest y-axis top for steps to food (a random walk in Woods1 is ~27)
STEPS_PERCENTILE = 90.0  # the y-axis top follows this percentile of the averaged curve...
STEPS_HEADROOM = 1.2  # ...times this
#: per-trial datasets drawn on one axes when several histories are plotted
COMPARED = ("steps", "mean_match_size")
#: and, when the histories are of the robot arena, also its performance measure
COMPARED_ARENA = COMPARED + ("time_to_goal",)
EXTRA_RATES = ("mean_psi", "mean_omega")  # drawn beside mean_mu when constructivism is on
LABELS = {
    "steps": "steps to food",
    "time_to_goal": "time to goal (simulated s)",
    "mean_mu": "mean mu",
    "mean_psi": "mean psi",
    "mean_omega": "mean omega",
    "mean_match_size": "mean [M] size",
    "mean_hidden": "mean hidden nodes",
}


def history_stem(path) -> str:
    """File name without ``.h5`` / ``.h5.partial``: the prefix of the figure names."""
    name = Path(path).name
    for suffix in (".h5.partial", ".h5"):
        if name.endswith(suffix):
            return name[: -len(suffix)]
    return Path(name).stem


def _label(name: str) -> str:
    return LABELS.get(name, name)


def new_axes(title: str, ylabel: str):
    fig = Figure(figsize=(7.0, 4.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.set_xlabel("trial (from 0)")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # trials are whole numbers
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title("\n".join(w for line in title.split("\n") for w in textwrap.wrap(line, 70)), fontsize=11)
    return fig, ax


def _save(fig: Figure, out: Path) -> Path:
    out = Path(out)
    for folder in (out.parent, *out.parent.parents):
        if folder.exists():
            if not folder.is_dir():
                raise OutputError(f"{out}: {str(folder)!r} is a file, not a folder")
            break
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    return out


def _x(n: int) -> np.ndarray:
    """Trial t is drawn at x = t (0-based, as ``ncs-des trials`` and ``--trajectory`` count)."""
    return np.arange(n)


def _runs(n: int) -> str:
    return f"mean of {n} run" + ("s" if n != 1 else "")


def _span(window: int, n: int) -> int:
    """The trials a moving average of ``window`` spans in a run of ``n`` trials at most."""
    return max(1, min(int(window), int(n)))


def mark_clipped(ax, curves, top: float) -> None:
    """Triangles on the top edge where ``curves`` (a list of 1-D arrays) run above ``top``;
    the legend says how many points and the highest value."""
    above = [(np.flatnonzero(np.isfinite(c) & (c > top)), c) for c in map(np.asarray, curves)]
    count = sum(len(i) for i, _ in above)
    if not count:
        return
    highest = max(float(np.max(c[i])) for i, c in above if len(i))
    label: str | None = f"{count} curve point{'s' if count != 1 else ''} above the axis (up to {highest:.4g})"
    for i, _ in above:
        if len(i):
            ax.plot(i, np.full(len(i), top), "^", color="tab:red", ms=4, clip_on=False, zorder=5, label=label)
            label = None  # one legend entry for all


def _draw(ax, per_run: np.ndarray, mean: np.ndarray, label: str) -> None:
    """The mean over runs, over faint lines for the runs themselves when there are several."""
    if per_run.shape[0] > 1:
        for row in per_run:
            ax.plot(_x(row.size), row, color="0.6", lw=0.5, alpha=0.4)
    ax.plot(_x(mean.size), mean, lw=1.5, label=label)


def _clip_steps(ax, curves, optimal: float = np.nan) -> None:
    """Linear y axis from 0 to max(STEPS_FLOOR, 1.2 * p90 of the curves), points above marked; see module doc."""
    values = np.concatenate([np.ravel(c) for c in curves]) if curves else np.empty(0)
    values = values[np.isfinite(values)]
    top = STEPS_HEADROOM * np.percentile(values, STEPS_PERCENTILE) if values.size else 0.0
    top = max(STEPS_FLOOR, top, 1.2 * optimal if np.isfinite(optimal) else 0.0)
    ax.set_ylim(0.0, top)
    mark_clipped(ax, curves, top)


def _shade_exploit(ax, f) -> None:
    """Shade the trials any run spent in the exploit phase (GA off, deterministic choice)."""
    if "exploit" not in an.trial_names(f):
        return
    cols = np.flatnonzero(an.mean_over_runs(an.trials(f, "exploit")) > 0)
    if cols.size:
        ax.axvspan(cols[0] - 0.5, cols[-1] + 0.5, color="0.88", zorder=0, label="exploit phase")


def mark_changes(ax, f, run: int | None = None) -> None:
    """Dotted vertical line before the first trial of each non-stationary change (none if the scenario is
    missing): a change ``at_time`` before the trial it fired in, in run ``run`` (None: the median over the
    runs, :func:`~ncs_des.history.reader.change_trials`)."""
    changes = sorted(set(an.change_trials(f, run))) if "scenario_resolved" in f else []
    for i, t in enumerate(changes):
        ax.axvline(t - 0.5, color="k", ls=":", lw=1.0, label="change" if i == 0 else None)


def _scenario(f) -> dict:
    """The resolved scenario, or {} for a history written without one (plots still work;
    a damaged one is a HistoryError)."""
    return an.resolved_scenario(f) if "scenario_resolved" in f else {}


def title_of(f, path, what: str) -> str:
    title = _scenario(f).get("title") or history_stem(path)
    return f"{title}: {what}"


def _history_axes(f, path, what: str, ylabel: str):
    """Axes of one history's figure: title, exploit shading and change lines in place."""
    fig, ax = new_axes(title_of(f, path, what), ylabel)
    _shade_exploit(ax, f)
    mark_changes(ax, f)
    return fig, ax


def finish(fig: Figure, ax, out: Path, outside: bool = False) -> Path:
    """The legend (inside, upper right; ``outside``: to the right of the axes), then the PNG at ``out``."""
    if ax.get_legend_handles_labels()[0]:
        where = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0)} if outside else {"loc": "upper right"}
        ax.legend(fontsize=8, **where)
    return _save(fig, out)


def _averaged_figure(f, path, name: str, what: str, window: int, ylabel: str | None = None):
    """A history figure of the run-averaged moving average of ``name``: (fig, ax, mean curve)."""
    per_run, mean = an.run_mean_moving_average(f, name, window)
    span = _span(window, per_run.shape[1])
    fig, ax = _history_axes(f, path, f"{what} ({span}-trial moving average)", ylabel or _label(name))
    _draw(ax, per_run, mean, _runs(per_run.shape[0]))
    return fig, ax, mean


def _steps_label(f) -> str:
    """``steps to food``, or to the world's own goal (:func:`~ncs_des.analysis.summary.goal_name`)."""
    return "steps per episode" if an.world_kind(f) == "gymnasium" else f"steps to {goal_name(f)}"


def _plot_steps(f, path, out: Path, window: int) -> Path:
    label = _steps_label(f)
    fig, ax, mean = _averaged_figure(f, path, "steps", label, window, label)
    optimal = an.summary(f)["optimal_steps"]
    if np.isfinite(optimal):
        ax.axhline(optimal, color="k", ls="--", lw=1.0, label=f"optimum {optimal:.2f}")
    _clip_steps(ax, [mean], optimal)
    return finish(fig, ax, out)


def _constructivism_on(f) -> bool:
    """psi and omega mean something only when a constructivism stage uses them;
    otherwise they are inherited unchanged and merely drift with selection."""
    plugins = _scenario(f).get("learner", {}).get("plugins", {})
    return plugins.get("constructivism", "none") != "none"


def _plot_rates(f, path, out: Path) -> Path:
    """Mean mu per trial over runs; psi and omega beside it when they self-adapt."""
    fig, ax = _history_axes(f, path, "self-adaptive rates", "mean rate")
    per_run = an.trials(f, "mean_mu")
    _draw(ax, per_run, an.mean_over_runs(per_run), _label("mean_mu"))
    if _constructivism_on(f):
        for name in (n for n in EXTRA_RATES if n in an.trial_names(f)):
            curve = an.mean_over_runs(an.trials(f, name))
            ax.plot(_x(curve.size), curve, lw=1.2, label=_label(name))
    # log scale: mu falls over two decades, and a threefold rise after a change
    # (0.008 -> 0.024 in non-stationary Woods1) is invisible on a linear axis
    ax.set_yscale("log")
    return finish(fig, ax, out)


def _plot_match(f, path, out: Path, window: int) -> Path:
    fig, ax, _ = _averaged_figure(f, path, "mean_match_size", "match set size", window)
    ax.set_ylim(bottom=0.0)
    return finish(fig, ax, out)


def _plot_hidden(f, path, out: Path) -> Path:
    """Mean connected hidden nodes per trial (paper Figs 4b, 5b), unsmoothed."""
    fig, ax = _history_axes(f, path, "connected hidden nodes", "mean hidden nodes per rule")
    per_run = an.trials(f, "mean_hidden")
    _draw(ax, per_run, an.mean_over_runs(per_run), _label("mean_hidden"))
    ax.set_ylim(bottom=0.0)
    return finish(fig, ax, out)


def _plot_time(f, path, out: Path) -> Path:
    """Time to goal per trial (paper Figs 8-11: no moving average), the scripted optimum dashed."""
    fig, ax = _history_axes(f, path, "time to goal", "time to goal (simulated s)")
    per_run = an.trials(f, "time_to_goal")
    mean = an.mean_over_runs(per_run)
    _draw(ax, per_run, mean, _runs(per_run.shape[0]))
    curves = [mean]
    if per_run.shape[0] > 2:  # one long trial in one run dominates the mean: show the median too
        median = np.nanmedian(per_run, axis=0)
        ax.plot(_x(median.size), median, lw=1.2, color="tab:orange", label="median of runs")
        curves.append(median)
    optimal = attribute(f, "optimal_time", float, np.nan)
    if np.isfinite(optimal):
        ax.axhline(optimal, color="k", ls="--", lw=1.0, label=f"scripted optimum {optimal:.1f} s")
    times = per_run[np.isfinite(per_run)]
    top = max(4 * optimal if np.isfinite(optimal) else 0.0, np.percentile(times, 90) if times.size else 0.0)
    if top > 0:
        ax.set_ylim(0.0, top)
        mark_clipped(ax, curves, top)
    return finish(fig, ax, out, outside=True)  # inside, the legend hides the early peaks


def plot_history(path, out_dir=None, window: int = 50) -> list[Path]:
    """Write ``<stem>-steps.png``, ``<stem>-mu.png`` and ``<stem>-match.png``, and
    ``<stem>-hidden.png`` when constructivism is on; return their paths.

    ``out_dir`` defaults to the directory of the history file.
    """
    path = Path(path)
    out = Path(out_dir) if out_dir is not None else path.parent
    stem = history_stem(path)
    with an.open_history(path) as f:
        if an.actions_last(f):
            return _plot_arena_history(f, path, out, stem)
        written = [
            _plot_steps(f, path, out / f"{stem}-steps.png", window),
            _plot_rates(f, path, out / f"{stem}-mu.png"),
            _plot_match(f, path, out / f"{stem}-match.png", window),
        ]
        if _constructivism_on(f):
            written.append(_plot_hidden(f, path, out / f"{stem}-hidden.png"))
        return written


def compared(paths) -> tuple[str, ...]:
    """The datasets :func:`plot_compare` draws for ``paths``: :data:`COMPARED`,
    and :data:`COMPARED_ARENA` when every one is a robot-arena history."""
    return COMPARED_ARENA if all(an.actions_last(p) for p in paths) else COMPARED


#: the optimum attribute drawn on a comparison of each dataset
OPTIMA = {"steps": ("optimal_steps", "optimum {:.2f}"), "time_to_goal": ("optimal_time", "scripted optimum {:.1f} s")}


def plot_compare(paths, labels, out_path, name: str = "steps", window: int = 50, trials=None, title: str = "",
                 subtitle: str = "") -> Path:  # fmt: skip
    """Several histories' run-averaged moving averages of one dataset on one axes (e.g. MLP vs RBF).

    ``trials`` limits the x range to the first that many trials (Fig. 6 shows 1000).  ``title``
    goes before the dataset's name, ``subtitle`` (e.g. the settings the curves share) below it.
    The first history's exploit phase is shaded, and the optimum is drawn when every history
    records the same one.
    """
    paths, labels = list(paths), list(labels)
    if len(paths) != len(labels):
        raise ValueError(f"plot_compare: {len(paths)} histories but {len(labels)} labels")
    curves = [an.run_mean_moving_average(path, name, window)[1] for path in paths]
    curves = [c if trials is None else c[: int(trials)] for c in curves]
    span = _span(window, max((c.size for c in curves), default=window))
    what = f"{_label(name)} ({span}-trial moving average, mean over runs)"
    head = f"{title}: {what}" if title else what
    fig, ax = new_axes(head + (f"\n{subtitle}" if subtitle else ""), _label(name))
    with an.opened(paths[0]) as f:
        _shade_exploit(ax, f)
    for mean, label in zip(curves, labels, strict=True):
        ax.plot(_x(mean.size), mean, lw=1.5, label=label)
    optimal = np.nan
    if name in OPTIMA:
        attr, text = OPTIMA[name]
        found = {attribute_of(p, attr) for p in paths}
        if len(found) == 1 and np.isfinite(value := found.pop()):
            optimal = value
            ax.axhline(optimal, color="k", ls="--", lw=1.0, label=text.format(optimal))
    if name == "steps":
        _clip_steps(ax, curves, optimal)
    if trials is not None:
        ax.set_xlim(-0.5, int(trials) - 0.5)
    return finish(fig, ax, out_path, outside=len(labels) > 4)


def attribute_of(path, name: str) -> float:
    """Root attribute ``name`` of a history as a float (NaN if it has none)."""
    with an.opened(path) as f:
        return attribute(f, name, float, np.nan)


def _plot_arena_history(f, path, out: Path, stem: str) -> list[Path]:
    """A robot-arena history: time to goal, rates, [M] size, hidden nodes, and
    the path of run 0's last logged trial (when trajectories were logged)."""
    from .arena import plot_trajectory  # lazy: pymunk, only for an arena history

    written = [
        _plot_time(f, path, out / f"{stem}-time.png"),
        _plot_rates(f, path, out / f"{stem}-mu.png"),
        _plot_match(f, path, out / f"{stem}-match.png", window=10),
        _plot_hidden(f, path, out / f"{stem}-hidden.png"),
    ]
    runs = an.run_indices(f)
    if runs and an.world_kind(f) == "arena" and an.trajectory_trials(f, runs[0]):
        written.append(plot_trajectory(f, out / f"{stem}-arena.png", runs[0]))
    return written
