"""The kernel's event vocabulary.

Everything that happens in a run is a SimPy event on one clock of integer
ticks (integer time keeps the event order bit-reproducible).  A world chooses
what a tick means: one grid move in a maze, a millisecond in the robot arena
(``world.tick_seconds``).

The vocabulary is shared by all worlds, so continuous-duration actions fit
without a redesign:

==================  ========================================================
``ACTION_END``      an action finished on its own (a grid move: duration 1)
``GOAL``            the action reached the goal: reward paid, trial ends
``SENSOR_SAMPLE``   the world sampled its sensors while an action runs
``BUMP``            a bump sensor fired and interrupted the running action
``TIMEOUT``         the action ran for its maximum duration
``DROPPED``         the learner chose to drop the running action
``STEP_LIMIT``      the trial hit ``run.max_steps_per_trial`` decisions (or, in
                    the arena, ``world.max_trial_seconds``) without reward
==================  ========================================================

A world answers an action with an :class:`Outcome` (the value of the SimPy
event it returns), and the learner sees it through the :class:`StepContext`.
"""

from __future__ import annotations

ACTION_END = "action_end"
GOAL = "goal"
SENSOR_SAMPLE = "sensor_sample"
BUMP = "bump"
TIMEOUT = "timeout"
DROPPED = "dropped"
STEP_LIMIT = "step_limit"

CAUSES = (ACTION_END, GOAL, SENSOR_SAMPLE, BUMP, TIMEOUT, DROPPED, STEP_LIMIT)


class Outcome:
    """What the world answered for one action.

    ``reward``: external reward; ``done``: the trial ended (goal reached);
    ``duration``: ticks the action lasted; ``cause``: one of :data:`CAUSES`.
    """

    __slots__ = ("reward", "done", "duration", "cause")

    def __init__(self, reward: float = 0.0, done: bool = False, duration: int = 1, cause: str = ACTION_END):
        self.reward = reward
        self.done = done
        self.duration = duration
        self.cause = cause

    def __repr__(self) -> str:
        return f"Outcome(reward={self.reward}, done={self.done}, duration={self.duration}, cause={self.cause!r})"


class StepContext:
    """One decision: the input, [M], the chosen action and [A], and the outcome.

    ``match`` / ``match_actions``: rows of [M] and the action each advocates;
    ``action_set``: rows of [A]; ``in_action_set``: which members of [M] are in
    [A] (so [M] - [A] is ``match[~in_action_set]``); ``match_fitness``: the
    fitness of [M]'s members, gathered once by the learner for the covering
    and selection stages of the same decision (None when a context is built by
    hand: then read ``learner.pop.fitness[ctx.match]``).

    A fresh context per decision keeps hooks free of hidden state; ``trial_end``
    marks the extra call of ``ncs_discover`` at the end of a trial.
    """

    __slots__ = (
        "x",
        "match",
        "match_actions",
        "action",
        "action_set",
        "in_action_set",
        "outcome",
        "explore",
        "step",
        "trial",
        "trial_time",
        "trial_end",
        "covered",
        "match_fitness",
    )

    def __init__(self, x=None, explore: bool = True, step: int = 0, trial: int = 0, trial_time: int = 0):
        self.x = x
        self.match = None
        self.match_actions = None
        self.action = -1
        self.action_set = None
        self.in_action_set = None  # bool over ctx.match: advocates ctx.action
        self.outcome = None
        self.explore = explore
        self.step = step
        self.trial = trial
        self.trial_time = trial_time
        self.trial_end = False
        self.covered = 0
        self.match_fitness = None
