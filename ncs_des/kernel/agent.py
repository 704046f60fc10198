"""The agent the kernel drives: what the trial loop calls on it, as a type.

:class:`Agent` is a :class:`typing.Protocol`: a
:class:`~ncs_des.learner.Learner` is one, and so is anything with the same
methods and counters (the arena's
:class:`~ncs_des.worlds.arena.scripted.ScriptedAgent`).  It names the
contract for type checkers only; the loop checks nothing of it at run time.

Per trial the loop calls :meth:`~Agent.decide` on each input, performs the
chosen ``ctx.action`` in the world, asks :meth:`~Agent.continue_action` at
each sensor sample of a lasting action, hands the world's answer to
:meth:`~Agent.learn`, and closes the trial with :meth:`~Agent.end_trial`; the
trial's record adds :meth:`~Agent.trial_fields` and the growth of
``covers`` and ``ga_events`` over the trial.  In a world of one-tick moves
given as a table (:meth:`~.world.World.move_table`) an agent may take a
trial's moves itself, in one compiled call: an agent with a ``mover()``
method (:class:`MovingAgent`) that returns a :class:`Mover` does; one
without it, or whose ``mover()`` returns None, takes every decision through
:meth:`~Agent.decide`, one at a time.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple, Protocol

if TYPE_CHECKING:
    import numpy as np

    from .outcomes import Outcome, StepContext
    from .trial import Trial
    from .world import MoveTable


class Moved(NamedTuple):
    """What a :class:`Mover` did: ``taken`` moves (ticks), leaving the world
    in ``state``; ``ended``: the last decision's context when the trial
    ended, else None, and then the next decision is the kernel's to take
    the ordinary way (``decide``, ``perform``, ``learn``) before it asks
    the mover again."""

    taken: int
    state: int
    ended: StepContext | None


class Mover(Protocol):
    """An agent's way of taking a trial's moves from a :class:`~.world.MoveTable` in one call."""

    def moves(self, table: MoveTable, state: int, trial: Trial) -> Moved:
        """Take moves of ``trial`` from ``state`` until the trial ends or a
        decision the mover leaves to the kernel, counting each in
        ``trial.stats`` and learning from it as :meth:`Trial.learn` would.

        :param table: the world now (it does not change during the call)
        :param state: where the world stands
        :param trial: the trial, its counts so far and its decision cap
        :return: what was done (used)"""
        ...


class Agent(Protocol):
    """What :func:`~ncs_des.kernel.trial.run_trials` calls on the agent."""

    @property
    def covers(self) -> int:
        """Covering events so far (the loop counts each trial's growth)."""
        ...

    @property
    def ga_events(self) -> int:
        """Discovery (GA) events so far (the loop counts each trial's growth)."""
        ...

    def decide(self, x: np.ndarray, explore: bool = True, trial: int = 0, trial_time: int = 0) -> StepContext:
        """A decision on input ``x``: a fresh context with ``match``,
        ``action`` and ``action_set`` set (``controls`` too in a world that
        takes some).  ``explore`` False: the exploit phase; ``trial_time``:
        the trial's ticks so far."""
        ...

    def continue_action(self, ctx: StepContext, x: np.ndarray) -> bool:
        """At a sensor sample ``x`` of the running action: keep it (True) or
        drop it; may change ``ctx.action`` and ``ctx.action_set``."""
        ...

    def learn(self, ctx: StepContext, outcome: Outcome) -> None:
        """Learn from the world's ``outcome`` of the decision ``ctx``."""
        ...

    def end_trial(self, ctx: StepContext) -> None:
        """The trial ended after decision ``ctx``."""
        ...

    def trial_fields(self) -> dict:
        """The agent's part of the trial's record (``{}``: none)."""
        ...


class MovingAgent(Agent, Protocol):
    """An :class:`Agent` that may take a trial's moves itself."""

    def mover(self) -> Mover | None:
        """Its :class:`Mover`, or None where it has none for this run."""
        ...
