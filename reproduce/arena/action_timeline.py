"""docs/figures/action-timeline.png: the events of a few consecutive actions of the event arena, on a timeline.

A real learning run (the scenario's learner built as ``ncs-des run`` builds it, replicate --run,
``[world] physics = "events"``), recorded by wrapping -- on the instances, no library code changed --
the world's ``act``, ``reflex``, ``observe`` and ``reset``, its arena's ``start`` (each contact
prediction), the learner's ``decide``, ``continue_action`` and ``learn``, and the SimPy
environment's ``timeout`` (the kernel's stretch timers, told from the world's events by who made
them).  Every kernel timer's cause is worked out from the clock as ``perform_lasting`` does (the
earliest of the next sample, the action's time-out and the trial's limit); the recorded outcomes
are checked against the learner's.

The window drawn is chosen by a fixed rule: the shortest run of consecutive actions (in simulated
time; the earliest on a tie) that holds a bump after at least --kept samples at which the action
was kept, a time-out, a drop at a sample and the goal (with its turnaround).  --numbers writes
every event of the window as text.

Usage: .venv/bin/python reproduce/arena/action_timeline.py [SCENARIO.toml] [--trials 12] [--run 0]
       [--kept 2] [-o docs/figures/action-timeline.png] [--numbers reproduce/arena/action-timeline.txt]
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, field

#: the cause codes of the recorded outcomes (Cause's values)
BUMP, GOAL, TIMEOUT, DROPPED, STEP_LIMIT = "bump", "goal", "timeout", "dropped", "step_limit"


@dataclass
class Stretch:
    """One stretch of the kernel: its timer (made at ``start``, due at ``due``) and the world's event, if any."""

    start: int
    due: int
    cause: str  # the timer's: "sample", "timeout" or "trial limit"
    contact: tuple[int, str] | None = None  # the world's event handed to this stretch: (due tick, cause)
    fired: int | None = None  # the tick the world's event fired at
    lapsed: bool = False  # the timer lapsed: the world's event came first (or at its tick)


@dataclass
class Action:
    """One decision and what became of it; ticks are the run's clock (microseconds)."""

    trial: int
    number: int  # its index in the trial
    start: int
    action: int
    stretches: list[Stretch] = field(default_factory=list)
    samples: list[tuple[int, bool, int]] = field(default_factory=list)  # (tick, kept, action after)
    predictions: list[tuple[int, float, int]] = field(default_factory=list)  # (tick, seconds ahead, shape type)
    observed: list[int] = field(default_factory=list)  # the ticks the world was sensed at while it ran
    reflex: tuple[int, int, str] | None = None  # (start, end, "reversal" | "turnaround")
    end: int = 0  # the tick the kernel's perform returned (after the reflex)
    cause: str = ""
    duration: int = 0  # the outcome's ticks (in the trial)


class Recorder:
    """Wraps one replicate's world, arena, learner and clock; keeps a list of :class:`Action`."""

    def __init__(self, world, learner, env):
        self.world, self.env = world, env
        self.actions: list[Action] = []
        self.orphan_predictions: list[tuple[int, float, int]] = []  # made by a stretch of no action (none expected)
        self.trial = -1
        self.trial_start = 0
        self.number = 0
        self._in_world: str | bool = False  # inside the world's act or reflex: "act", "reflex"
        self._running = False  # between a decision and its outcome
        self._current: Action | None = None
        self._stretch: Stretch | None = None
        self._wrap_clock(env)
        self._wrap_world(world)
        self._wrap_learner(learner)

    # -------------------------------------------------------------- clock
    def _wrap_clock(self, env):
        timeout = env.timeout

        def recorded_timeout(delay=0, value=None):
            event = timeout(delay, value)
            if not self._in_world and self._current is not None:  # the kernel's own timer of a stretch
                self._stretch = Stretch(env.now, env.now + delay, self._timer_cause(delay))
                self._current.stretches.append(self._stretch)
                self._pending_contact_to_stretch()
            return event

        env.timeout = recorded_timeout

    def _timer_cause(self, delay: int) -> str:
        """The kernel timer's cause, as perform_lasting picks it (the trial's limit, then the time-out, first)."""
        w, now, a = self.world, self.env.now, self._current
        in_action = now - a.start + delay
        in_trial = now - self.trial_start + delay
        if in_trial >= w.max_trial_ticks:
            return "trial limit"
        if in_action >= w.max_action_ticks:
            return "timeout"
        return "sample"

    # -------------------------------------------------------------- world
    def _wrap_world(self, world):
        act, reflex, observe, reset = world.act, world.reflex, world.observe, world.reset
        start = world.arena.start
        self._contact: tuple | None = None

        def recorded_start(speed, turn, horizon=math.inf):
            seconds, kind = start(speed, turn, horizon)
            if self._in_world == "act":
                entry = (self.env.now, seconds, kind)
                (self._current.predictions if self._current is not None else self.orphan_predictions).append(entry)
            return seconds, kind

        def recorded_act(env, action, ticks, controls=None):
            self._in_world = "act"
            try:
                event = act(env, action, ticks) if controls is None else act(env, action, ticks, controls=controls)
            finally:
                self._in_world = False
            self._contact = None
            if event is not None:  # a SimPy Timeout: its delay and value are private attributes
                self._contact = (env.now + event._delay, event._value.cause.value)
                event.callbacks.append(self._fired)
            return event

        def recorded_reflex(env, outcome):
            self._in_world = "reflex"
            try:
                event = reflex(env, outcome)
            finally:
                self._in_world = False
            kind = "turnaround" if outcome.cause.value == GOAL else "reversal"
            self._current.reflex = (env.now, env.now + event._delay, kind)
            return event

        def recorded_observe():  # at a sample the pose is evaluated in closed form
            if self._running:  # (not the input of a decision, or a reset's)
                self._current.observed.append(self.env.now)
            return observe()

        def recorded_reset():
            self.trial += 1
            self.trial_start = self.env.now
            self.number = 0
            return reset()

        world.arena.start = recorded_start
        world.act, world.reflex = recorded_act, recorded_reflex
        world.observe, world.reset = recorded_observe, recorded_reset

    def _pending_contact_to_stretch(self):
        """The world's event of act (made just before the kernel's timer) belongs to the stretch just begun."""
        if self._contact is not None:
            self._stretch.contact = self._contact
            self._contact = None

    def _fired(self, event):
        """The world's event fired (first, or at the timer's tick): the stretch's timer lapses."""
        stretch = self._stretch
        stretch.fired = self.env.now
        stretch.lapsed = True  # the world's event was first or at the timer's tick (the kernel then ends the action)

    # ------------------------------------------------------------ learner
    def _wrap_learner(self, learner):
        decide, continue_action, learn = learner.decide, learner.continue_action, learner.learn

        def recorded_decide(x, explore=True, trial=0, trial_time=0):
            ctx = decide(x, explore, trial, trial_time)
            self._current = Action(self.trial, self.number, self.env.now, int(ctx.action))
            self.actions.append(self._current)
            self.number += 1
            self._running = True
            return ctx

        def recorded_continue(ctx, x):
            kept = continue_action(ctx, x)
            self._current.samples.append((self.env.now, bool(kept), int(ctx.action)))
            return kept

        def recorded_learn(ctx, outcome):
            a = self._current
            a.end, a.cause, a.duration = self.env.now, outcome.cause.value, outcome.duration
            self._running = False
            return learn(ctx, outcome)

        learner.decide, learner.continue_action, learner.learn = recorded_decide, recorded_continue, recorded_learn


def record_run(scenario: str, trials: int, index: int) -> Recorder:
    """Run replicate ``index`` of ``scenario`` for ``trials`` trials, recorded."""
    from ncs_des.config.loading import load  # lazy: --help answers without the package's imports
    from ncs_des.runs.build import build_run, run_replicate

    loaded = load(scenario, [f"run.trials={trials}", "run.exploit_trials=0", "world.physics=events"])
    replicate = build_run(loaded, index)
    world = replicate.world
    env = world.clock(0)
    recorder = Recorder(world, replicate.learner, env)
    run_replicate(loaded, index, replicate, env=env)
    return recorder


# ------------------------------------------------------------------ checks
def check(recorder: Recorder) -> None:
    """The recording agrees with the learner's outcomes: every action's stretches tile it, its last
    stretch says why it ended, and its duration is the stretches' plus the reflex's ticks in the action."""
    for a in recorder.actions:
        if not a.cause:
            continue  # (the last action of a run cut short: none here)
        where = f"trial {a.trial} action {a.number}"
        ticks = [s.due - s.start for s in a.stretches]
        assert all(s.start == e.due for e, s in zip(a.stretches, a.stretches[1:], strict=False)), where
        assert a.stretches[0].start == a.start, where
        last = a.stretches[-1]
        if a.cause in (BUMP, GOAL):
            assert last.lapsed and last.contact is not None and last.contact[1] == a.cause, where
            assert last.fired == last.contact[0] <= last.due and a.reflex[0] == last.fired, where
            back = a.reflex[1] - a.reflex[0] if a.cause == BUMP else 0
            assert a.duration == sum(ticks[:-1]) + last.fired - last.start + back, where
        else:
            assert not last.lapsed and a.duration == sum(ticks), where
            expected = {TIMEOUT: "timeout", STEP_LIMIT: "trial limit", DROPPED: "sample"}[a.cause]
            assert last.cause == expected, where
            if a.cause == DROPPED:
                assert a.samples and a.samples[-1][0] == last.due and not a.samples[-1][1], where
        assert all(s.contact is None for s in a.stretches[:-1]), where  # a world event ends the action it is in
        assert all(kept for _, kept, _ in a.samples[:-1]), where
        assert [t for t, _, _ in a.samples] == a.observed, where  # the world sensed at every sample, and only then
    assert not recorder.orphan_predictions


# --------------------------------------------------------------- the window
def tags(a: Action, kept: int) -> set[str]:
    """The cases action ``a`` shows: "kept bump" (a bump after at least ``kept`` samples that kept it),
    "timeout", "dropped", "goal"."""
    found = set()
    if a.cause == BUMP and sum(k for _, k, _ in a.samples) >= kept:
        found.add("kept bump")
    if a.cause in (TIMEOUT, DROPPED, GOAL):
        found.add(a.cause)
    return found


def window(actions: list[Action], kept: int) -> tuple[int, int]:
    """``(i, j)``: actions ``i .. j - 1``, the shortest consecutive run of them (simulated time from the
    first decision to the last action's end, its reflex included; the earliest on a tie) that shows every
    case of :func:`tags`."""
    need = {"kept bump", "timeout", "dropped", "goal"}
    best = None
    for i in range(len(actions)):
        have: set[str] = set()
        for j in range(i, len(actions)):
            have |= tags(actions[j], kept)
            if have >= need:
                span = actions[j].end - actions[i].start
                if best is None or span < best[0]:
                    best = (span, i, j + 1)
                break
    if best is None:
        raise SystemExit(f"no window of consecutive actions shows every case in {len(actions)} actions: "
                         "more --trials")
    return best[1], best[2]


# ---------------------------------------------------------------- as text
def switches(a: Action) -> list[int]:
    """The ticks of the samples at which the continuation stage kept ``a`` but changed the action running."""
    found, running = [], a.action
    for tick, kept, after in a.samples:
        if kept and after != running:
            found.append(tick)
        running = after
    return found


def summary(actions: list[Action]) -> str:
    """What the run's stretches did, counted."""
    ends = [a.stretches[-1] for a in actions if a.cause in (BUMP, GOAL)]
    same = sum(s.fired == s.due for s in ends)
    first = sum(s.fired == s.start for s in ends)
    carried = sum(not a.predictions for a in actions if a.cause in (BUMP, GOAL))
    switched = sum(len(switches(a)) for a in actions)
    return (f"{len(ends)} contacts (bumps and goals), {same} at the timer's own tick (the world's event wins), "
            f"{first} at a stretch's first tick; {carried} of them predicted at an earlier decision (the same "
            f"motion went on); {switched} samples at which the continuation stage changed the running action")


NAMES = ("forward", "left", "right")
TIMER_TEXT = {"sample": "sample", "timeout": "time-out", "trial limit": "trial limit"}
SHAPES = {2: "wall", 3: "box", 4: "west bumper", 5: "east bumper"}


def seconds(ticks: int, t0: int) -> str:
    """``ticks`` as seconds after ``t0``."""
    return f"{(ticks - t0) / 1e6:.6f}"


def events(actions: list[Action], t0: int) -> list[str]:
    """Every event of ``actions``, in the order the kernel meets them, one line each (seconds from
    ``t0``); a run of samples that kept an action is one line."""
    # at one tick: a timer or world event fires, the reflex ends, the outcome, the next decision, its
    # prediction, the world's event handed to the stretch
    FIRE, REFLEX, OUTCOME, DECISION, PREDICTION, HANDED = range(6)
    rows: list[tuple[int, int, str]] = []
    for k, a in enumerate(actions, 1):
        rows.append((a.start, DECISION, f"decision {k} (trial {a.trial}, action {a.number}): {NAMES[a.action]}"))
        for p, ahead, kind in a.predictions:
            text = "no contact within the 5 s horizon" if ahead == math.inf else (
                f"{SHAPES.get(kind, kind)} in {ahead:.6f} s, at {seconds(p + math.ceil(ahead * 1e6 - 1e-6), t0)}")
            rows.append((p, PREDICTION, f"  world: motion started, contact predicted: {text}"))
        if not a.predictions:
            rows.append((a.start, PREDICTION, "  world: the same motion goes on: its prediction stands"))
        for s in a.stretches:
            if s.contact is not None:
                rows.append((s.start, HANDED, f"  world: act() hands the kernel the {s.contact[1]} event, due at "
                             f"{seconds(s.contact[0], t0)}, with the kernel's {s.cause} timer due at "
                             f"{seconds(s.due, t0)}"))
            if s.lapsed:
                rows.append((s.fired, FIRE, f"  world: the {s.contact[1]} event fires; the kernel's {s.cause} timer "
                             f"due at {seconds(s.due, t0)} lapses"))
            elif s.cause != "sample":
                into = (s.due - a.start) / 1e6
                text = f"  kernel: the {TIMER_TEXT[s.cause]} timer fires ({into:.3f} s into the action)"
                rows.append((s.due, FIRE, text))
        run: list[int] = []
        changed = switches(a)
        for n, (tick, kept, after) in enumerate(a.samples):
            plain = kept and tick not in changed
            if plain:
                run.append(tick)
            if run and (not plain or n + 1 == len(a.samples)):
                span = f", at {seconds(run[0], t0)} .. {seconds(run[-1], t0)}" if len(run) > 1 else ""
                rows.append((run[0], FIRE, f"  kernel: {len(run)} sample{'s' if len(run) > 1 else ''}, kept{span}"))
                run = []
            if not kept:
                rows.append((tick, FIRE, "  kernel: sample, dropped"))
            elif not plain:
                rows.append((tick, FIRE, f"  kernel: sample, kept, the continuation stage now runs {NAMES[after]}"))
        if a.reflex is not None:
            begin, end, kind = a.reflex
            what = "reversal (in the action)" if kind == "reversal" else "turnaround (in no trial)"
            rows.append((end, REFLEX, f"  world: the {what} ends, {(end - begin) / 1e6:.6f} s after the contact"))
        rows.append((a.end, OUTCOME, f"  outcome: {a.cause}, {a.duration / 1e6:.6f} s in the trial"))
    rows.sort(key=lambda r: (r[0], r[1]))
    return [f"{seconds(t, t0):>9}  {text}" for t, _, text in rows]


# ---------------------------------------------------------------- the figure
LANES = ("decisions", "kernel timer:\nsamples", "kernel timer:\ntime-out", "world: predicted\ncontact", "world: reflex")
COLOURS = {0: "tab:blue", 1: "tab:green", 2: "tab:purple"}  # forward, left, right
CAUSE_TEXT = {DROPPED: "dropped", TIMEOUT: "time-out", BUMP: "bump", GOAL: "goal", STEP_LIMIT: "trial limit"}
#: where a label may go, in points from its anchor: tried in turn until it overlaps nothing drawn
AROUND = [(dx, dy) for dy in (14, -16, 26, -28) for dx in (0, 30, -30, 60, -60, 100, -100, 150, -150)]
#: tried after a label's own places
FALLBACK = [(dx, dy) for dy in (15, -15, 28, -28) for dx in range(0, 301, 25) for dx in (dx, -dx)]


class Labels:
    """Places annotations where they overlap no other label, marker or bar (display boxes)."""

    def __init__(self, fig, ax):
        self.fig, self.ax = fig, ax
        self.boxes: list = []
        fig.canvas.draw()
        self.renderer = fig.canvas.get_renderer()

    def obstacle_points(self, xs, ys, size: float = 5.0) -> None:
        from matplotlib.transforms import Bbox

        for px, py in self.ax.transData.transform(list(zip(xs, ys, strict=True))):
            self.boxes.append(Bbox.from_extents(px - size, py - size, px + size, py + size))

    def obstacle(self, artist) -> None:
        self.boxes.append(artist.get_window_extent(self.renderer))

    def place(self, text: str, xy, offsets=AROUND, arrow: bool = True, **style):
        from matplotlib.text import Text

        frame = self.ax.get_window_extent(self.renderer)
        style = {"fontsize": 6.3, "ha": "center", "va": "center", "color": "0.15"} | style
        props = {"arrowstyle": "-", "color": "0.55", "lw": 0.5, "shrinkA": 1, "shrinkB": 3} if arrow else None
        offsets = [*offsets, *FALLBACK]
        for k, (dx, dy) in enumerate(offsets):
            ann = self.ax.annotate(text, xy, xytext=(dx, dy), textcoords="offset points",
                                   arrowprops=props if (dx, dy) != (0, 0) else None, zorder=5, **style)
            ann.update_positions(self.renderer)
            box = Text.get_window_extent(ann, self.renderer).expanded(1.04, 1.25)
            inside = frame.x0 <= box.x0 and box.x1 <= frame.x1 and frame.y0 <= box.y0 and box.y1 <= frame.y1
            if k == len(offsets) - 1 or (inside and not any(box.overlaps(b) for b in self.boxes)):
                self.boxes.append(box)
                return ann
            ann.remove()
        return None


def draw(actions: list[Action], trial_starts: list[int], path: str, title: str) -> None:
    import matplotlib  # lazy: --help answers without matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # lazy: after the backend is chosen
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    t0 = actions[0].start
    end = max(a.end for a in actions)

    def x(tick: int) -> float:
        return (tick - t0) / 1e6

    fig, ax = plt.subplots(figsize=(16 / 1.5, 7 / 1.5), dpi=150)
    fig.subplots_adjust(left=0.1, right=0.99, top=0.9, bottom=0.2)
    yd, ys, yt, yc, yr = range(len(LANES) - 1, -1, -1)
    for k in range(len(LANES)):
        ax.axhline(k, color="0.92", lw=0.6, zorder=0)
    ax.set_yticks(range(len(LANES) - 1, -1, -1), LANES, fontsize=7)
    ax.set_ylim(-0.55, len(LANES) - 0.45)
    ax.set_xlim(-0.2, x(end) + 0.2)
    points: list[tuple[float, float]] = []
    width_points = 72 * fig.get_figwidth() * (0.99 - 0.1)
    points_per_second = width_points / (x(end) + 0.4)
    bars = []
    notes: list[tuple] = []  # (text, (x, y), style): placed once every marker is drawn

    def mark(px, py, **style):
        ax.plot([px], [py], ls="", zorder=3, **style)
        points.append((px, py))

    motion_end = {}
    for a in actions:
        last = a.stretches[-1]
        motion_end[id(a)] = last.fired if last.lapsed else last.due
    for k, a in enumerate(actions, 1):
        colour = COLOURS[a.action]
        last = a.stretches[-1]
        stop = motion_end[id(a)]
        # decisions: the action's bar from its decision to where its motion ends
        bars.append(ax.barh(yd, x(stop) - x(a.start), left=x(a.start), height=0.3, color=colour, alpha=0.3,
                            edgecolor=colour, lw=0.6)[0])
        mark(x(a.start), yd, marker="D", ms=4, color=colour)
        notes.append((f"{k}", (x(a.start), yd), {"color": colour, "weight": "bold", "fontsize": 7},
                      [(0, 13), (6, 13), (-6, 13), (12, 13), (-12, 13), (0, 24), (8, 24), (-8, 24)]))
        end_text = CAUSE_TEXT[a.cause] + (" (5 s)" if a.cause == TIMEOUT else "")
        notes.append((end_text, (x(stop), yd), {},
                      [(dx, dy) for dy in (-14, -25) for dx in (-14, -30, 0, 14, -50, 30)]))
        # the kernel's timers: every sample, the lapsed timer, the time-out
        for s in a.stretches:
            if s.lapsed:
                mark(x(s.due), ys, marker="o", ms=5, mfc="white", mec="tab:red")
            elif s.cause == "sample":
                kept = next(kept for t, kept, _ in a.samples if t == s.due)
                if kept:
                    ax.plot([x(s.due)] * 2, [ys - 0.11, ys + 0.11], color="0.5", lw=0.7)
                else:
                    mark(x(s.due), ys, marker="x", ms=5, mew=1.3, color="tab:red")
        ax.plot([x(a.start), x(min(a.start + 5_000_000, stop))], [yt, yt], color="tab:orange", lw=1.3, alpha=0.55,
                solid_capstyle="butt")
        mark(x(a.start), yt, marker="|", ms=6, color="tab:orange")
        if last.cause == "timeout" and not last.lapsed:
            mark(x(last.due), yt, marker="*", ms=10, color="tab:orange")
            notes.append((f"the time-out timer fires, 5 s after decision {k}", (x(last.due), yt), {},
                          [(-120, -13), (-120, 13)]))
        if a.cause in (TIMEOUT, BUMP) and len(a.samples) > 2:
            notes.append((f"kept at {len(a.samples)} samples", ((x(a.start) + x(stop)) / 2, ys), {},
                          [(0, 14), (0, -15)]))
        # the world's predictions, the event handed to the kernel, and its firing
        for p, ahead, kind in a.predictions:
            if ahead == math.inf:
                mark(x(p), yc, marker="^", ms=5, mfc="white", mec="0.3")
                continue
            due = p + math.ceil(ahead * 1e6 - 1e-6)
            mark(x(p), yc, marker="^", ms=5, color="0.3")
            owner = next(m for m, b in enumerate(actions, 1) if b.start <= p < b.end)
            # the prediction holds while its motion lasts: to the next motion's prediction
            held = min([q[0] for b in actions for q in b.predictions if q[0] > p] + [end])
            fired = any(s.fired == due for b in actions for s in b.stretches)
            ax.plot([x(p), x(min(due, held))], [yc, yc], color="0.3", lw=0.9, ls=":")
            if not fired:
                ax.plot([x(held), x(due)], [yc, yc], color="0.75", lw=0.7, ls=":")
                mark(x(due), yc, marker="o", ms=5, mfc="white", mec="0.4")
                by = next((m for m, b in enumerate(actions, 1) if b.predictions and b.predictions[0][0] == held), None)
                after = f"decision {by} changed the motion" if by is not None else "the motion changed"
                notes.append((f"{SHAPES.get(kind, kind)}, predicted at decision {owner}:\nnot reached, {after}",
                              (x(due), yc), {}, [(0, -19), (0, 19), (-60, -19), (-60, 19), (60, -19)]))
        for s in a.stretches:
            if s.contact is not None:
                mark(x(s.start), yc, marker="|", ms=12, mew=1.4, color="tab:red")
            if s.lapsed:
                mark(x(s.fired), yc, marker="*", ms=8, color="tab:red")
                predicted = next((q, b) for b in actions for q in b.predictions
                                 if q[1] != math.inf and q[0] + math.ceil(q[1] * 1e6 - 1e-6) == s.fired)
                q, b = predicted
                made = actions.index(b) + 1
                notes.append((f"{s.contact[1]}, predicted at decision {made}\n({q[1]:.3f} s ahead); act() hands it\n"
                              "to the stretch it falls in", (x(s.fired), yc), {},
                              [(dx, dy) for dy in (-22, 22) for dx in (60, -60, 90, -90)]))
                notes.append((f"{s.contact[1]} first: the timer due\n{(s.due - s.fired) / 1e6:.3f} s later lapses",
                              (x(s.due), ys), {}, [(dx, dy) for dy in (-18, 18) for dx in (60, -60, 90, -90)]))
        # the reflex
        if a.reflex is not None:
            begin, finish, kind = a.reflex
            if kind == "turnaround":
                ax.barh(yr, x(finish) - x(begin), left=x(begin), height=0.3, color="white", edgecolor="tab:red",
                        hatch="////", lw=0.6)  # (its label goes on it)
                text = f"turnaround: {(finish - begin) / 1e6:.3f} s, in no trial"
                offsets = [(0, 0)]
                style = {"bbox": {"boxstyle": "square,pad=0.15", "fc": "white", "ec": "none"}, "arrow": False}
            else:
                bars.append(ax.barh(yr, x(finish) - x(begin), left=x(begin), height=0.3, color="tab:red",
                                    alpha=0.45, edgecolor="tab:red", lw=0.6)[0])
                text = f"bump's reversal: 10 cm back;\n{(finish - begin) / 1e6:.3f} s, in the action"
                offsets = [(-6 - 0.5 * (x(finish) - x(begin)) * points_per_second, 0)]
                style = {"ha": "right", "arrow": False}
            notes.insert(0, (text, ((x(begin) + x(finish)) / 2, yr), style, offsets))  # placed first: beside its bar
    # the same motion carried into the next decision: no new prediction
    for k, a in enumerate(actions[1:], 2):
        if not a.predictions:
            ax.plot([x(a.start)] * 2, [yc - 0.08, yc + 0.08], color="0.3", lw=0.8)
            notes.append((f"decision {k}: same motion, no new prediction", (x(a.start), yc), {},
                          [(dx, dy) for dy in (15, -15) for dx in (60, 90, -60, 120)]))
    first_drop = next(((k, a) for k, a in enumerate(actions, 1) if a.cause == DROPPED), None)
    if first_drop is not None:
        k, a = first_drop
        notes.append((f"decision {k} dropped at a sample", (x(a.samples[-1][0]), ys), {},
                      [(dx, dy) for dy in (15, -15) for dx in (60, 90, 120, -60)]))
    for start in trial_starts:
        if t0 < start <= end:
            bars.append(ax.axvline(x(start), color="0.55", lw=0.8, ls="--", zorder=0))
            trial = next(a.trial for a in actions if a.start == start)
            style = {"va": "top", "ha": "left", "arrow": False}
            notes.append((f"trial {trial} starts", (x(start), len(LANES) - 0.45), style, [(3, -2)]))

    ax.set_xlabel("simulated seconds from the first decision drawn (one kernel tick = 1 microsecond)", fontsize=7.5)
    ax.tick_params(axis="x", labelsize=7)
    ax.set_title(title, fontsize=9)
    for side in ("top", "right", "left"):
        ax.spines[side].set_visible(False)
    handles = [
        Patch(color=COLOURS[0], alpha=0.35, label="forward"),
        Patch(color=COLOURS[1], alpha=0.35, label="left"),
        Patch(color=COLOURS[2], alpha=0.35, label="right"),
        Line2D([], [], marker="D", ls="", color="0.3", ms=4, label="decision"),
        Line2D([], [], marker="|", ls="", color="0.5", ms=6, label="sample: kept"),
        Line2D([], [], marker="x", ls="", color="tab:red", ms=5, mew=1.3, label="sample: dropped"),
        Line2D([], [], marker="o", ls="", mfc="white", mec="tab:red", ms=5, label="timer lapsed"),
        Line2D([], [], color="tab:orange", lw=1.3, alpha=0.55, label="time-out pending"),
        Line2D([], [], marker="*", ls="", color="tab:orange", ms=8, label="time-out fires"),
        Line2D([], [], marker="^", ls=":", color="0.3", ms=5, lw=0.9, label="contact predicted"),
        Line2D([], [], marker="^", ls="", mfc="white", mec="0.3", ms=5, label="none within 5 s"),
        Line2D([], [], marker="o", ls="", mfc="white", mec="0.4", ms=5, label="predicted, not reached"),
        Line2D([], [], marker="|", ls="", color="tab:red", ms=8, mew=1.4, label="event handed to the kernel"),
        Line2D([], [], marker="*", ls="", color="tab:red", ms=9, label="contact event fires"),
        Patch(facecolor="tab:red", alpha=0.45, label="reversal (in the action)"),
        Patch(facecolor="white", edgecolor="tab:red", hatch="////", label="turnaround (in no trial)"),
    ]
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=8, fontsize=6.3,
              frameon=False, handlelength=1.6, columnspacing=1.1)
    labels = Labels(fig, ax)
    labels.obstacle_points(*zip(*points, strict=True))
    for bar in bars:
        labels.obstacle(bar)
    for text, xy, style, offsets in notes:
        style = dict(style)
        labels.place(text, xy, offsets, arrow=style.pop("arrow", len(text) > 3), **style)
    fig.savefig(path, dpi=150)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenario", nargs="?", default="scenarios/phototaxis.toml", metavar="SCENARIO.toml")
    parser.add_argument("--trials", type=int, default=12, help="trials of the run searched for the window")
    parser.add_argument("--run", type=int, default=0, help="the replicate (its seeds: the scenario's run.seed)")
    parser.add_argument("--kept", type=int, default=2, help="samples that kept the bumping action, at least")
    parser.add_argument("-o", default="docs/figures/action-timeline.png")
    parser.add_argument("--numbers", default=None, help="write the window's events here as text (else stdout)")
    args = parser.parse_args(argv)
    recorder = record_run(args.scenario, args.trials, args.run)
    check(recorder)
    i, j = window(recorder.actions, args.kept)
    shown = recorder.actions[i:j]
    first, last = shown[0], shown[-1]
    trial_starts = [a.start for a in recorder.actions if a.number == 0]
    t0 = first.start
    lines = [
        f"# .venv/bin/python reproduce/arena/action_timeline.py {args.scenario} --trials {args.trials} "
        f"--run {args.run} --kept {args.kept} -o {args.o}" + (f" --numbers {args.numbers}" if args.numbers else ""),
        f"# run {args.run} of {args.scenario} (physics = \"events\", 1 tick = 1 us), {args.trials} trials, "
        f"{len(recorder.actions)} actions; the window: trial {first.trial} action {first.number} .. trial "
        f"{last.trial} action {last.number} ({len(shown)} actions), from {t0 / 1e6:.6f} s on the run's clock",
        f"# the window: the shortest run of consecutive actions (the earliest on a tie) holding a bump after "
        f">= {args.kept} samples that kept the action, a time-out, a drop and the goal",
        f"# in the whole run: {summary(recorder.actions)}",
        "# seconds from the window's first decision",
    ]
    lines += events(shown, t0)
    text = "\n".join(lines) + "\n"
    if args.numbers:
        with open(args.numbers, "w", encoding="utf-8") as out:
            out.write(text)
    else:
        sys.stdout.write(text)
    title = (f"{len(shown)} consecutive actions of a T-NCS learning run in the event arena ({args.scenario}, "
             f"run {args.run}: trial {first.trial}, action {first.number} to trial {last.trial}, action {last.number})")
    draw(shown, trial_starts, args.o, title)
    print(f"wrote {args.o}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
