"""The kernel's event vocabulary: why an action ended, what the world answered, one decision.

Everything that happens in a run is a SimPy event on one clock of integer
ticks (integer time keeps the event order bit-reproducible).  A world says
what a tick is (``World.tick_seconds``): one grid move in a maze, a
millisecond in the robot arena.  A world answers each action, or each stretch
of a lasting action, with an :class:`Outcome` (the value of the SimPy event it
returns), and the learner sees the decision through a :class:`StepContext`.
"""

from __future__ import annotations

import warnings
from enum import StrEnum
from typing import Any, NamedTuple


class Cause(StrEnum):
    """Why an action, or a stretch of one, ended: ``Outcome.cause``.

    The values are the strings the history and the docs use.
    """

    ACTION_END = "action_end"  #: the action finished on its own (a grid move lasts one tick)
    GOAL = "goal"  #: the action reached the goal: reward paid, the trial terminates
    SENSOR_SAMPLE = "sensor_sample"  #: the world sampled its sensors while the action runs
    BUMP = "bump"  #: a bump sensor fired and interrupted the running action
    TIMEOUT = "timeout"  #: the action ran for the world's maximum duration
    DROPPED = "dropped"  #: the continuation stage dropped the running action
    STEP_LIMIT = "step_limit"  #: the trial is truncated: the decision cap or the world's trial time limit


#: a cause's code in the action log (``record.actions_every``): its index here
CAUSE_CODES = tuple(Cause)


class _OutcomeFields(NamedTuple):
    reward: float = 0.0
    terminated: bool = False
    duration: int = 1
    cause: Cause = Cause.ACTION_END


class Outcome(_OutcomeFields):
    """What the world answered for one action (immutable; the kernel makes a
    new one when it truncates a trial).

    ``reward``: the external reward; ``terminated``: the trial terminated at the
    goal (Gymnasium's ``terminated``; truncation is ``cause == Cause.STEP_LIMIT``);
    ``duration``: ticks the action lasted; ``cause``: a :class:`Cause`.

    ``terminated`` was called ``done``: ``Outcome(done=...)`` and ``outcome.done``
    still work, with a :class:`DeprecationWarning`.
    """

    __slots__ = ()

    def __new__(cls, reward: float = 0.0, terminated: bool = False, duration: int = 1, cause: Cause = Cause.ACTION_END,
                **old):
        if old:
            if set(old) != {"done"}:
                raise TypeError(f"Outcome() got an unexpected keyword argument {next(k for k in old if k != 'done')!r}")
            warnings.warn("Outcome(done=...) is now Outcome(terminated=...)", DeprecationWarning, stacklevel=2)
            terminated = old["done"]
        return tuple.__new__(cls, (reward, terminated, duration, cause))

    @property
    def done(self) -> bool:
        """The old name of :attr:`terminated` (deprecated)."""
        warnings.warn("Outcome.done is now Outcome.terminated", DeprecationWarning, stacklevel=2)
        return self.terminated

    @property
    def truncated(self) -> bool:
        """The trial ended at a limit, not at the goal."""
        return self.cause is Cause.STEP_LIMIT


def step_outcome(reward: float, terminated: bool, truncated: bool, duration: int = 1) -> Outcome:
    """A Gymnasium step's answer as the kernel's :class:`Outcome`: ``terminated``
    is the goal (``Cause.GOAL``, done), else ``truncated`` is ``Cause.STEP_LIMIT``,
    else the action ended on its own (``Cause.ACTION_END``)."""
    if terminated:
        return Outcome(reward, True, duration, Cause.GOAL)
    return Outcome(reward, False, duration, Cause.STEP_LIMIT if truncated else Cause.ACTION_END)


class StepContext:
    """One decision: the input, [M], the chosen action and [A], and the outcome.

    ``x``: the input; ``match`` / ``match_actions``: rows of [M] and the action
    each advocates; ``action``; ``action_set``: rows of [A];
    ``in_action_set``: which members of [M] are in [A] (so [M] - [A] is
    ``match[~in_action_set]``); ``outcome``: what the world answered, once it
    has; ``explore``: False in the exploit phase (GA off, deterministic
    selection); ``step`` / ``trial`` / ``trial_time``: the learner's step
    count, the trial and the trial's ticks so far at the decision;
    ``trial_end``: set for the extra call of ``ncs_discover`` when the trial
    ends; ``covered``: rules covering wrote; ``match_fitness``: the fitness of
    [M]'s members, gathered once by the learner for covering and selection
    (None when a context is built by hand: then read
    ``learner.pop.fitness[ctx.match]``); ``credited``: the sets of rows a
    reinforcement stage updated this step, in order, if it says (the
    accuracy-based NCS's GA runs in them; None otherwise); ``controls``: the
    real values the action takes in a world with ``controls`` (a turn rate),
    set by the action-selection stage (None otherwise).

    A fresh context per decision keeps hooks free of hidden state.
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
        "credited",
        "controls",
    )

    # (for type checkers: the slots the decision fills in are Any, None until it has)
    x: Any  # np.ndarray
    match: Any  # np.ndarray of row indices
    match_actions: Any  # np.ndarray of actions
    action: int
    action_set: Any  # np.ndarray of row indices
    in_action_set: Any  # np.ndarray of bools
    outcome: Any  # Outcome
    explore: bool
    step: int
    trial: int
    trial_time: int
    trial_end: bool
    covered: int
    match_fitness: Any  # np.ndarray, or None
    credited: Any  # a tuple of np.ndarray, or None
    controls: Any  # tuple of floats, or None

    def __init__(self, x=None, explore: bool = True, step: int = 0, trial: int = 0, trial_time: int = 0):
        self.x = x
        self.match = None
        self.match_actions = None
        self.action = -1
        self.action_set = None
        self.in_action_set = None
        self.outcome = None
        self.explore = explore
        self.step = step
        self.trial = trial
        self.trial_time = trial_time
        self.trial_end = False
        self.covered = 0
        self.match_fitness = None
        self.credited = None
        self.controls = None
