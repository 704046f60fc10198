"""Build the SimPy environment for one run and drive it to the end."""

from __future__ import annotations

import simpy

from .continuous import timed_trials
from .process import trials


def simulate(world, learner, run, changes, hooks) -> simpy.Environment:
    """Run the agent process to completion; return the environment (its
    ``now`` is the simulated time in ticks).  Worlds whose actions last
    (``world.continuous``) get the continuous-action process."""
    env = simpy.Environment()
    ordered = sorted(changes, key=lambda c: c.at_trial)  # stable: file order within a trial
    agent = timed_trials if getattr(world, "continuous", False) else trials
    env.process(agent(env, world, learner, run, ordered, hooks))
    env.run()
    return env
