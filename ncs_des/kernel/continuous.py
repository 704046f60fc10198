"""The agent process for worlds whose actions last (T-NCS, paper section 8).

Per trial: decide ([M], an action, [A]); then the action *runs*, and the
world answers each stretch of it with one SimPy event:

* ``SENSOR_SAMPLE`` every ``world.sample_ticks``: the continuation stage
  (``ncs_continue``) sees the new input and keeps the action or drops it;
* ``BUMP``: a bump sensor fired; the world has stopped the robot and reversed
  it (that time is inside the event), and the action ends;
* ``GOAL``: the lit bumper was hit; reward, the trial ends;
* the action ends by ``TIMEOUT`` after ``world.max_action_ticks``, and the
  trial by ``STEP_LIMIT`` after ``world.max_trial_ticks`` (or
  ``run.max_steps_per_trial`` decisions) without the goal.

When an action ends the learner is reinforced with an :class:`Outcome` whose
``duration`` is the action's whole length in ticks, and decides again.  Only
the world's events advance the clock, so a physics step is not a SimPy event:
the world steps its physics up to the next event and schedules that one.
"""

from __future__ import annotations

from ..plugins.manager import observer_caller
from .events import BUMP, DROPPED, SENSOR_SAMPLE, STEP_LIMIT, TIMEOUT, Outcome
from .process import start_trial, trial_record


def run_action(env, world, learner, ctx, trial_start: int, counts: dict):
    """Run ``ctx.action`` until it ends; return its :class:`Outcome`.

    A SimPy sub-process (``yield from``): ``ctx.action`` and ``ctx.action_set``
    may change on the way (continuation).  Each world event's value is an
    :class:`Outcome` for that stretch, whose ``duration`` counts towards the
    action (a bump's includes the reverse; the goal's excludes the turnaround
    that starts the next trial)."""
    duration = 0
    in_trial = env.now - trial_start
    while True:
        horizon = min(world.sample_ticks, world.max_action_ticks - duration, world.max_trial_ticks - in_trial - duration)
        answer = yield world.advance(env, ctx.action, horizon)
        duration += answer.duration
        cause = answer.cause
        if cause != SENSOR_SAMPLE:  # BUMP or GOAL: the world's own events
            break
        if in_trial + duration >= world.max_trial_ticks:
            cause = STEP_LIMIT
            break
        if duration >= world.max_action_ticks:
            cause = TIMEOUT
            break
        counts["samples"] += 1
        if not learner.continue_action(ctx, world.observe()):
            cause = DROPPED
            break
    return Outcome(answer.reward, answer.done, duration, cause)


def timed_trials(env, world, learner, run, changes, hooks):
    """Run trials ``0 .. run.trials - 1`` of a continuous-action world."""
    pending = list(changes)
    exploit_from = run.trials - run.exploit_trials
    on_trial_end = observer_caller(hooks, "ncs_trial_end")
    tick = world.tick_seconds
    learner.tick_seconds = tick
    for trial in range(run.trials):
        explore, (covers0, ga0), x = start_trial(pending, trial, exploit_from, world, learner, hooks)
        start = env.now
        counts = {"samples": 0, BUMP: 0, TIMEOUT: 0, DROPPED: 0}
        steps = 0
        reward = 0.0
        match_sum = action_sum = 0
        elapsed = 0
        while True:
            ctx = learner.decide(x, explore, trial, elapsed)
            match_sum += len(ctx.match)
            action_sum += len(ctx.action_set)
            outcome = yield from run_action(env, world, learner, ctx, start, counts)
            steps += 1
            elapsed += outcome.duration
            if not outcome.done and steps >= run.max_steps_per_trial:
                outcome.cause = STEP_LIMIT
            if outcome.cause in counts:
                counts[outcome.cause] += 1
            learner.learn(ctx, outcome)
            reward += outcome.reward
            if outcome.done or outcome.cause == STEP_LIMIT:
                break
            x = world.observe()
        learner.end_trial(ctx)
        if on_trial_end is not None:
            record = trial_record(
                learner, trial, steps, reward, not explore, match_sum, action_sum,
                learner.covers - covers0, learner.ga_events - ga0, start, start + elapsed,
            )  # fmt: skip
            record.update(
                time_to_goal=elapsed * tick,
                reached=int(outcome.done),
                bumps=counts[BUMP],
                timeouts=counts[TIMEOUT],
                drops=counts[DROPPED],
                samples=counts["samples"],
                actions=steps,
            )
            record.update(world.trial_extras())
            on_trial_end(learner=learner, record=record)
