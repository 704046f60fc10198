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
``covers`` and ``ga_events`` over the trial.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    import numpy as np

    from .outcomes import Outcome, StepContext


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
