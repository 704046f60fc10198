"""Scheduled non-stationary changes, and the one place that replays them.

A change is a scenario ``[[changes]]`` entry: a ``kind`` that its world
declares (``World.changes``) and ``at_trial``, the 0-based trial before which
it applies (after ``at_trial`` trials).  Several at one trial apply in file
order.  :class:`ChangeSchedule` applies them in that order as trials start
(the kernel), and :func:`replay` brings a fresh world to where a run's world
stood at a given trial (validation, the cell analysis, the arena picture).
"""

from __future__ import annotations

from pydantic import Field

from ..errors import ScenarioError
from ..strict import Strict


class ChangeBase(Strict):
    """What every change kind has; a world's change models derive from it and
    narrow ``kind`` to a ``Literal``."""

    kind: str
    at_trial: int = Field(ge=0, description="applied before this 0-based trial, i.e. after at_trial trials")


class ChangeSchedule:
    """Changes in the order they apply: by ``at_trial``, file order within a trial."""

    def __init__(self, changes=(), after: int = 0):
        """``after``: the first trial still to run (a resumed run's world has
        the changes before it applied already)."""
        ordered = sorted(enumerate(changes), key=lambda item: item[1].at_trial)
        self._pending = [item for item in ordered if item[1].at_trial >= after]

    def apply_due(self, world, trial: float, announce=None) -> None:
        """Apply every pending change with ``at_trial <= trial``, in order, and
        call ``announce(change, trial)`` after each.  A change the world refuses is a
        :class:`ScenarioError` whose key starts ``changes.<i>.``."""
        pending = self._pending
        while pending and pending[0][1].at_trial <= trial:
            index, change = pending.pop(0)
            try:
                world.apply_change(change)
            except ScenarioError as exc:
                raise ScenarioError(f"changes.{index}.{exc}") from None
            if announce is not None:
                announce(change, trial)


def replay(world, changes, upto_trial: float = float("inf")) -> None:
    """Apply to ``world`` every change due by the start of trial ``upto_trial``
    (``at_trial <= upto_trial``; all of them by default), as a run would."""
    ChangeSchedule(changes).apply_due(world, upto_trial)
