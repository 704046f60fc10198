"""Build the SimPy environment for one run and drive it to the end."""

from __future__ import annotations

from typing import Callable, NamedTuple

import simpy

from ..worlds.changes import ChangeSchedule
from .trial import run_trials


class Plan(NamedTuple):
    """How long a run is: what the trial loop reads of a scenario's ``[run]``
    (a :class:`~ncs_des.config.scenario.RunConfig` serves as one too)."""

    trials: int
    exploit_trials: int = 0
    max_steps_per_trial: int = 10000


class Observers(NamedTuple):
    """Callables the trial loop calls by keyword, or None to skip the work:
    ``trial_end(learner=, record=)`` after each trial and
    ``change(learner=, world=, change=, trial=)`` after each scheduled change.
    (The learner calls the step observers itself.)"""

    trial_end: Callable | None = None
    change: Callable | None = None


def simulate(world, agent, plan, changes=(), observers: Observers = Observers()) -> simpy.Environment:
    """Run the agent process to completion; return the environment (its
    ``now`` is the simulated time in ticks)."""
    env = simpy.Environment()
    env.process(run_trials(env, world, agent, plan, ChangeSchedule(changes), observers))
    env.run()
    return env
