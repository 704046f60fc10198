"""Build the SimPy environment for one run and drive it to the end."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, NamedTuple

from .changes import ChangeSchedule
from .trial import run_trials

if TYPE_CHECKING:
    from .agent import Agent


class Plan(NamedTuple):
    """How long a run is: what the trial loop reads of a scenario's ``[run]``
    (a :class:`~ncs_des.config.scenario.RunConfig` serves as one too)."""

    trials: int
    exploit_trials: int = 0
    max_steps_per_trial: int = 10000


class Observers(NamedTuple):
    """Callables the trial loop calls by keyword, or None to skip the work:
    ``trial_end(learner=, record=)`` after each trial and
    ``change(learner=, world=, change=, trial=, index=, time=)`` after each
    scheduled change (``trial``: the trial it fired in, before its first
    action for an ``at_trial`` change; ``index``: its place in
    ``[[changes]]``; ``time``: simulated seconds since the run began).
    (The learner calls the step observers itself.)"""

    trial_end: Callable | None = None
    change: Callable | None = None


class Start(NamedTuple):
    """Where a resumed run starts: its next trial and the clock at that moment
    (the world must stand where it stood then, changes included: the
    ``at_trial`` ones before ``trial`` and, when ``trial`` > 0, the timed ones
    due by ``now``, which a run fires by the end of the action they come due
    in, so before the trial boundary it was stopped at)."""

    trial: int = 0
    now: int = 0


def simulate(world, agent: Agent, plan, changes=(), observers: Observers = Observers(), start: Start = Start(),
             stop=None, env=None,
             log_actions: bool = False):
    """Run the agent process from ``start`` to the end of the plan, or until
    ``stop()`` says so after a trial; return the environment (its ``now`` is
    the simulated time in ticks, when the last trial ended).  ``env``: an environment to run in (its
    clock at ``start.now``), else the world's (``world.clock``); ``log_actions``: each trial's
    record carries its action log (:func:`~ncs_des.kernel.trial.run_trials`)."""
    env = world.clock(start.now) if env is None else env
    schedule = ChangeSchedule(changes, after=start.trial, now=start.now, tick_seconds=world.tick_seconds)
    agent_process = env.process(run_trials(env, world, agent, plan, schedule, observers, start.trial, stop,
                                           log_actions))
    env.run(until=agent_process)  # not to an empty schedule: a world's abandoned events and its own processes stay
    return env
