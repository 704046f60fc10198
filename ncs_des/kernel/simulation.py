"""Build the SimPy environment for one run and drive it to the end."""

from __future__ import annotations

import simpy

from .process import trials


def simulate(world, learner, run, changes, hooks) -> simpy.Environment:
    """Run the agent process to completion; return the environment (its
    ``now`` is the simulated time in ticks)."""
    env = simpy.Environment()
    ordered = sorted(changes, key=lambda c: c.at_trial)  # stable: file order within a trial
    env.process(trials(env, world, learner, run, ordered, hooks))
    env.run()
    return env
