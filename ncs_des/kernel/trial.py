"""The agent process: one trial loop for every world.

:func:`run_trials` is a SimPy process (a generator).  Per trial it applies the
scenario changes due, starts the world, and repeats *decide -> perform ->
learn* until the goal or a limit; in the exploit phase (the last
``exploit_trials``) decisions are made with ``explore`` False (GA off,
deterministic selection).

Worlds differ only in how one action is performed, a sub-generator:
:func:`perform_move` yields the one event of a :class:`World` action (a grid
move); :func:`perform_lasting` runs a :class:`TimedWorld` action stretch by
stretch -- sensor samples (where the continuation stage keeps or drops it),
bumps, the goal, time-outs and the trial's time limit.  :class:`TrialStats`
counts what happened and builds the per-trial record (with ``log_actions``,
a row per action too: :data:`ACTION_LOG_COLUMNS`).  :class:`Trial` takes one
decision at a time (decide, then learn from the outcome, and close the trial):
the loop drives it, and so does a user's own loop (:class:`ncs_des.agent.NCSAgent`);
:func:`perform_action` performs one action outside the loop (an environment's step).

A world that is not one of ours runs behind a :class:`~.guard.CheckedWorld`,
which checks each answer as it comes (an input's type, shape, dtype and
finiteness, each event and :class:`Outcome`), as the learner checks what a
third-party stage returns; each trial's extras are checked here.  A breach
stops the run with :class:`~ncs_des.errors.ContractBroken` naming the world,
or the plugin and its hook, and the trial and step.  The loops below read as
the algorithm: the checks are in the wrapper.

The agent is a :class:`~ncs_des.learner.Learner` or anything with the same
``decide``, ``continue_action``, ``learn``, ``end_trial`` and
``trial_fields`` methods and ``covers`` / ``ga_events`` counters (the arena's
scripted controller is one): an :class:`~ncs_des.kernel.agent.Agent`.
"""

from __future__ import annotations

from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ContractBroken
from .changes import tick_time
from .guard import checked_world, extras_problem, placed
from .outcomes import CAUSE_CODES, Cause, Outcome
from .world import TimedWorld

if TYPE_CHECKING:
    from .agent import Agent, Mover

#: a count of nothing per cause, copied for each trial (cheaper than building it)
NO_CAUSES = dict.fromkeys(Cause, 0)
#: the causes the loops test on every step, as module names (an enum member
#: lookup on the class costs ~90 ns, a module global ~20 ns)
SENSOR_SAMPLE, STEP_LIMIT = Cause.SENSOR_SAMPLE, Cause.STEP_LIMIT
#: the columns of a trial's action log, one row per action: when it started
#: and how long it lasted (seconds into the trial: ticks x ``tick_seconds``),
#: the action chosen and the one running when it ended (the continuation
#: stage may change it), why it ended (an index into
#: :data:`~ncs_des.kernel.outcomes.CAUSE_CODES`), the reward it was paid, and
#: the sizes of [M] and [A] when it was chosen
ACTION_LOG_COLUMNS = ("start", "duration", "action", "action_end", "cause", "reward", "match_size", "action_set_size")
CAUSE_CODE = {cause: code for code, cause in enumerate(CAUSE_CODES)}


class TrialStats:
    """What one trial did: decisions, [M] and [A] sizes, reward, ticks and the
    causes that ended its actions (``causes[Cause.BUMP]``...; ``SENSOR_SAMPLE``
    counts the samples at which the continuation stage was asked).  With
    ``log_actions``, ``log`` holds a row per action (:data:`ACTION_LOG_COLUMNS`,
    times in ticks until :meth:`record`); else it is None.  ``agent`` None: a
    trial with no learner to count covers and GA events of (an environment's
    own episode, :mod:`ncs_des.envs.arena`)."""

    __slots__ = (
        "trial", "explore", "start", "steps", "reward", "elapsed", "match_sum", "action_sum", "causes", "reached",
        "log", "_covers", "_ga_events", "_chosen",
    )  # fmt: skip

    log: list[tuple] | None
    _chosen: Any  # (action, |[M]|, |[A]|), once a logged decision is made

    def __init__(self, trial: int, explore: bool, start: int, agent: Agent | None, log_actions: bool = False):
        self.trial = trial
        self.explore = explore
        self.start = start
        self.steps = 0
        self.reward = 0.0
        self.elapsed = 0  # ticks of the trial's actions so far
        self.match_sum = 0
        self.action_sum = 0
        self.causes = NO_CAUSES.copy()
        self.reached = False
        self.log = [] if log_actions else None
        self._chosen = None  # (action, |[M]|, |[A]|) of the decision being performed, when logging
        self._covers = agent.covers if agent is not None else 0
        self._ga_events = agent.ga_events if agent is not None else 0

    def decided(self, ctx) -> None:
        """A decision was made: count the sizes of its [M] and [A] (before a
        lasting action's continuation can shrink [A])."""
        self.match_sum += len(ctx.match)
        self.action_sum += len(ctx.action_set)
        if self.log is not None:
            self._chosen = (ctx.action, len(ctx.match), len(ctx.action_set))

    def performed(self, outcome: Outcome, ctx) -> None:
        """The decision's action ended with ``outcome`` (``ctx.action``: the action then running)."""
        if self.log is not None:
            action, match, action_set = self._chosen
            self.log.append((self.elapsed, outcome.duration, action, ctx.action, CAUSE_CODE[outcome.cause],
                             outcome.reward,
                             match, action_set))  # fmt: skip
        self.steps += 1
        self.elapsed += outcome.duration
        self.reward += outcome.reward
        self.causes[outcome.cause] += 1
        self.reached = outcome.terminated

    def record(self, agent: Agent, world) -> dict:
        """The per-trial record (what the history stores under ``trials/``):
        the kernel's counts, the agent's ``trial_fields()`` and the world's
        ``trial_extras()``; worlds whose actions last add their time and the
        causes that ended actions; with the action log, ``action_log``."""
        steps = self.steps
        record: dict[str, Any] = {
            "trial": self.trial,
            "steps": steps,
            "reward": self.reward,
            "exploit": int(not self.explore),
            "mean_match_size": self.match_sum / steps if steps else 0.0,
            "mean_action_size": self.action_sum / steps if steps else 0.0,
            "covers": agent.covers - self._covers,
            "ga_events": agent.ga_events - self._ga_events,
            "start_time": self.start,
            "duration": self.elapsed,
        }
        record.update(agent.trial_fields())
        if self.log is not None:
            log = np.array(self.log, dtype=np.float64).reshape(-1, len(ACTION_LOG_COLUMNS))
            log[:, :2] *= world.tick_seconds
            record["action_log"] = log
        if isinstance(world, TimedWorld):
            causes = self.causes
            record.update(
                time_to_goal=self.elapsed * world.tick_seconds,
                reached=int(self.reached),
                bumps=causes[Cause.BUMP],
                timeouts=causes[Cause.TIMEOUT],
                drops=causes[Cause.DROPPED],
                samples=causes[Cause.SENSOR_SAMPLE],
                actions=steps,
            )
        extras = world.trial_extras()
        if type(extras) is not dict and extras_problem(extras) is not None:
            raise ContractBroken(f"trial_extras() returned a bad value: {extras_problem(extras)}")
        record.update(extras)
        return record


def perform_move(env, world, agent, ctx, stats, changes=None):
    """Perform ``ctx.action`` as the world's one event; return its outcome.
    ``changes``: not used (a timed change due during the event applies when
    it ends, :func:`run_trials`)."""
    return (yield world.perform(env, ctx.action))


class TimedChanges:
    """The timed changes of a run as an action meets them: ``next_tick`` (the
    tick of the next pending one, :data:`~.changes.NEVER` if none) and
    ``fire(now)``, which applies those due by tick ``now`` in the trial
    ``trial`` (set by the trial loop) and announces each."""

    __slots__ = ("schedule", "world", "announce", "trial")

    def __init__(self, schedule, world, announce=None, trial: int = 0):
        self.schedule, self.world, self.announce, self.trial = schedule, world, announce, trial

    @property
    def next_tick(self) -> float:
        return self.schedule.next_tick

    def fire(self, now: int) -> None:
        self.schedule.fire(self.world, self.trial, now, self.announce)


def perform_lasting(env, world, agent, ctx, stats, changes: TimedChanges | None = None):
    """Run ``ctx.action`` until it ends; return its :class:`Outcome`, whose
    ``duration`` is the action's whole length in ticks.

    Each stretch the kernel waits on the first of its own timers and the
    world's event (:meth:`~.world.TimedWorld.act`).  The timers -- the next
    sensor sample, the action's time-out, the trial's time limit -- are one
    timeout at the earliest of them, on a whole number of the world's
    ``step_ticks``; the world's event is a bump or the goal, after which the
    kernel waits on the world's :meth:`~.world.TimedWorld.reflex` and the
    action ends.  When the timer fires first: at the trial's limit the
    trial is truncated (``STEP_LIMIT``), at the action's the action times
    out, else it is a sensor sample, where the continuation stage keeps or
    drops the action (it may change ``ctx.action`` and ``ctx.action_set``
    on the way).  A world with ``controls`` gets ``ctx.controls``, as the
    decision set them.

    ``changes``: the run's pending timed changes (None: there are none).  When
    the next one comes due before the timer, the stretch ends at its tick (on
    the first whole world step at or after it): the kernel applies it (and any
    other due then), announces it, and drives the same action with the same
    controls on to the timer in a new stretch -- no sample is counted and the
    continuation stage is not asked.  A change due at the timer's own tick
    applies before the sample reads the world; a world event at the change's
    tick wins, and the change applies after its reflex (:func:`run_trials`)."""
    duration = 0
    in_trial = stats.elapsed
    controls = {"controls": ctx.controls} if world.controls else {}  # set at the decision, kept while it runs
    step = world.step_ticks
    act, timeout = world.act, env.timeout
    while True:
        horizon = min(world.sample_ticks, world.max_action_ticks - duration,
                      world.max_trial_ticks - in_trial - duration)
        ticks = max(step, horizon - horizon % step)  # the timer on a whole world step, at least one
        ran = 0  # ticks of the way to the timer run so far (stretches end early only at a timed change)
        while True:
            part = ticks - ran
            if changes is not None:
                until = changes.next_tick - env.now
                if until < part:  # (a due change has fired: until >= 1) the stretch ends at the change's tick
                    part = max(step, -(-int(until) // step) * step)
            event = act(env, ctx.action, part, **controls)
            timer = timeout(part)
            if event is None:
                yield timer
            else:
                yield env.any_of((event, timer))
                if event.processed:  # the world's event, first or at the timer's tick: the action ends with it
                    contact = event.value
                    after = yield world.reflex(env, contact)
                    return Outcome(contact.reward, contact.terminated, duration + ran + contact.duration + after,
                                   contact.cause)
            ran += part
            if changes is not None and env.now >= changes.next_tick:
                changes.fire(env.now)
            if ran >= ticks:
                break
        duration += ticks
        cause = _stretch_end(world, agent, ctx, stats, in_trial + duration, duration)
        if cause is not None:
            return Outcome(0.0, False, duration, cause)


def _stretch_end(world, agent, ctx, stats, in_trial: int, duration: int):
    """Where a stretch that ran out (no bump, no goal) leaves the action,
    ``in_trial`` ticks into the trial and ``duration`` into the action: the
    trial's limit (``STEP_LIMIT``), the action's time-out (``TIMEOUT``), else
    a sensor sample, where the continuation stage keeps the action (None) or
    drops it (``DROPPED``)."""
    if in_trial >= world.max_trial_ticks:
        return STEP_LIMIT
    if duration >= world.max_action_ticks:
        return Cause.TIMEOUT
    stats.causes[SENSOR_SAMPLE] += 1
    return None if agent.continue_action(ctx, world.observe()) else Cause.DROPPED


def performer(world):
    """The sub-generator that performs one action of ``world``:
    :func:`perform_move` for a :class:`World`, :func:`perform_lasting` for
    a :class:`TimedWorld`."""
    return perform_lasting if isinstance(world, TimedWorld) else perform_move


class _Continues:
    """The agent of an action performed without a learner: the action runs to its end."""

    @staticmethod
    def continue_action(ctx, x) -> bool:
        return True


def perform_action(env, world, ctx, stats: TrialStats, agent=None) -> Outcome:
    """Take one action outside the trial loop: run ``ctx.action`` on ``env``'s
    clock until it ends (:func:`perform_lasting` for a :class:`TimedWorld`,
    :func:`perform_move` otherwise) and return its :class:`Outcome`.
    ``stats``: the trial it belongs to (its time so far; the sensor samples
    are counted into it); ``agent``: whose ``continue_action`` keeps or drops
    a lasting action at each sample (None: it runs to its end).  The caller
    records the outcome (:meth:`TrialStats.performed`)."""
    process = env.process(performer(world)(env, world, _Continues if agent is None else agent, ctx, stats))
    env.run(until=process)
    return process.value


class Trial:
    """One trial's decisions, taken one at a time: the bookkeeping shared by
    every driver of a learner (the kernel's :func:`run_trials`, and
    :class:`ncs_des.agent.NCSAgent` in a user's loop).

    ``decide(x)`` asks the agent for a decision and counts it; the driver
    performs the action; ``learn(ctx, outcome)`` truncates the trial at the
    decision cap ``max_steps`` (None: no cap), counts the outcome, reinforces
    the decision and says whether the trial ended (the goal, or
    ``Cause.STEP_LIMIT``); ``end(ctx)`` closes the trial in the agent.
    ``stats``: its :class:`TrialStats` (its ``record`` is the trial's row)."""

    __slots__ = ("agent", "number", "explore", "max_steps", "stats")

    def __init__(self, agent, number: int, explore: bool, start: int, log_actions: bool = False,
                 max_steps: int | None = None):
        self.agent = agent
        self.number = number
        self.explore = explore
        self.max_steps = max_steps
        self.stats = TrialStats(number, explore, start, agent, log_actions)

    def decide(self, x):
        """The agent's decision on input ``x`` (a :class:`~.events.StepContext`), counted."""
        ctx = self.agent.decide(x, self.explore, self.number, self.stats.elapsed)
        self.stats.decided(ctx)
        return ctx

    def learn(self, ctx, outcome: Outcome) -> bool:
        """The decision ``ctx`` was performed with ``outcome``: counted and
        reinforced (as ``Cause.STEP_LIMIT`` when it reached the decision cap
        without the goal); True when the trial ended."""
        stats = self.stats
        if not outcome.terminated and self.max_steps is not None and stats.steps + 1 >= self.max_steps:
            outcome = outcome._replace(cause=STEP_LIMIT)
        stats.performed(outcome, ctx)
        self.agent.learn(ctx, outcome)
        return outcome.terminated or outcome.cause is STEP_LIMIT

    def end(self, ctx) -> None:
        """Close the trial in the agent (its last decision: ``ctx``)."""
        self.agent.end_trial(ctx)


def run_trials(env, world, agent: Agent, plan, schedule, observers, first: int = 0, stop=None,
               log_actions: bool = False):
    """Run trials ``first .. plan.trials - 1`` of ``agent`` in ``world``.

    ``plan``: ``trials``, ``exploit_trials`` and ``max_steps_per_trial`` (a
    scenario's ``[run]``); ``schedule``: a
    :class:`~ncs_des.kernel.changes.ChangeSchedule`; ``observers``: an
    :class:`~ncs_des.kernel.simulation.Observers`; ``stop``: a callable asked
    after each trial's observers, True to end the run there; ``log_actions``:
    each record carries the trial's ``action_log``.  A trial is
    truncated (``Cause.STEP_LIMIT``) after ``max_steps_per_trial`` decisions
    or, in a timed world, ``world.max_trial_ticks`` without the goal.

    The changes due apply at the start of each trial, before the world's
    ``reset``: the ``at_trial`` ones and any timed one whose tick has come
    (``at_time = 0``).  A timed change that comes due while an action's
    stretch runs applies at its tick (:func:`perform_lasting`); one that comes
    due while none runs (a reflex, a world's one-event action) applies when
    the action's outcome is in, before anything else (the learner has not
    seen the outcome yet).  Each is announced to ``observers.change`` with
    the trial it fired in, its index in ``[[changes]]`` and the simulated
    time, in seconds since the run began.  With no timed change pending this
    costs one test of a local flag per action."""
    perform = performer(world)
    checked = checked_world(world)  # the world's answers, checked unless it is one of ours
    # a trusted world of one-tick moves, with no timed change and no action log: the agent may take the moves
    tabled = checked is world and not schedule.timed and not log_actions and world.move_table() is not None
    find = getattr(agent, "mover", None) if tabled else None
    mover = find() if find is not None else None
    exploit_from = plan.trials - plan.exploit_trials
    max_steps = plan.max_steps_per_trial
    trial_end, change = observers.trial_end, observers.change
    tick = world.tick_seconds
    announce = None if change is None else (
        lambda i, c, t, now: change(learner=agent, world=world, change=c, trial=t, index=i, time=tick_time(now, tick)))
    fire = schedule.fire
    pending = TimedChanges(schedule, world, announce) if schedule.timed else None  # None: no timed change, ever
    for trial in range(first, plan.trials):
        fire(world, trial, env.now, announce)
        if pending is not None:
            pending.trial = trial
            if not schedule.timed:
                pending = None
        explore = trial < exploit_from
        stats = None
        try:  # free until something raises: a breach gets its trial and step
            x = checked.reset()
            taken = Trial(agent, trial, explore, env.now, log_actions, max_steps)
            stats = taken.stats
            if mover is not None:
                ctx = yield from take_moves(env, world, mover, taken)
            else:
                while True:
                    ctx = taken.decide(x)
                    outcome = yield from perform(env, checked, agent, ctx, stats, pending)
                    if pending is not None and env.now >= schedule.next_tick:  # due in a reflex or a one-event action
                        fire(world, trial, env.now, announce)
                    if taken.learn(ctx, outcome):
                        break
                    x = checked.observe()
            taken.end(ctx)
            if trial_end is not None:
                trial_end(learner=agent, record=frozen(stats.record(agent, world)))
        except ContractBroken as exc:
            if exc.where:
                raise
            raise placed(exc, world, trial, 0 if stats is None else stats.steps) from exc
        if stop is not None and stop():
            return


def take_moves(env, world, mover: Mover, taken: Trial):
    """Run trial ``taken`` in a world of one-tick moves (a :class:`~.world.MoveTable`)
    through the agent's ``mover``, which takes the moves it can in one call
    each, the clock advanced by their ticks; a decision it leaves is taken
    the ordinary way (:meth:`Trial.decide`, the world's ``perform``,
    :meth:`Trial.learn`).  Returns the trial's last decision's context."""
    table = world.move_table()
    while True:
        moved = mover.moves(table, world.move_state(), taken)
        if moved.taken:
            yield env.timeout(moved.taken)
        world.enter_state(moved.state)
        if moved.ended is not None:
            return moved.ended
        ctx = taken.decide(world.observe())
        outcome = yield world.perform(env, ctx.action)
        if taken.learn(ctx, outcome):
            return ctx


def frozen(record: dict) -> MappingProxyType:
    """A read-only view of ``record`` whose arrays are read-only too: every
    observer sees the record as the kernel built it."""
    for value in record.values():
        if isinstance(value, np.ndarray):
            value.flags.writeable = False
    return MappingProxyType(record)
