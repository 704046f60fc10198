"""Scheduled non-stationary changes, and the one place that replays them.

A change is a scenario ``[[changes]]`` entry: a ``kind`` that its world
declares (``World.changes``) and when it applies, exactly one of

* ``at_trial``: the 0-based trial before which it applies (after
  ``at_trial`` trials);
* ``at_time``: simulated seconds since the run began, in a world that takes
  timed changes (``World.takes_timed_changes``).  It fires at tick
  ``round(at_time / world.tick_seconds)`` of the run's clock, as a scheduled
  event: while an action of a :class:`~.world.TimedWorld` runs, the kernel
  ends the stretch there, applies it and drives the same action on with a
  new stretch (no sensor sample, no continuation decision; the world
  predicts its contacts again at that ``act``); a change that comes due
  while no stretch runs (during a reflex, or a world's one-event action)
  applies as soon as that is over, before anything else happens
  (:func:`~.trial.perform_lasting`, :func:`~.trial.run_trials`).

Changes due at one moment apply in the order they came due, changes due at
the same moment in file order (so several ``at_trial`` changes of one trial
in file order, as always).  :class:`ChangeSchedule` applies them as a run
goes (the kernel), and :func:`replay` brings a fresh world to where a run's
world stood after a given trial (validation, the cell analysis, the arena
picture), from the record of when each change fired (the history's
``changes_fired``) where there is one.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from pydantic import Field, model_serializer, model_validator

from ..errors import ScenarioError
from ..strict import Strict, invalid

#: no pending timed change: the tick of the next one is never reached
NEVER = math.inf


class ChangeBase(Strict):
    """What every change kind has; a world's change models derive from it and
    narrow ``kind`` to a ``Literal``.  Exactly one of ``at_trial`` and
    ``at_time`` says when it applies."""

    kind: str
    at_trial: int | None = Field(
        None, ge=0, description="applied before this 0-based trial, i.e. after at_trial trials"
    )
    at_time: float | None = Field(
        None, ge=0, description="applied at this simulated time, seconds since the run began (worlds that take "
                                "timed changes: World.takes_timed_changes)"
    )  # fmt: skip

    @model_validator(mode="after")
    def _one_time(self):
        if self.at_trial is None and self.at_time is None:
            raise invalid(("at_trial",), "missing: say when the change applies, at_trial (a 0-based trial) or "
                                         "at_time (simulated seconds since the run began)", "missing")  # fmt: skip
        if self.at_trial is not None and self.at_time is not None:
            raise invalid(("at_time",), "expected at_trial or at_time, not both (when the change applies)")
        return self

    @model_serializer(mode="wrap")
    def _without_unset_time(self, handler):
        """The change as data, without the one of ``at_trial`` / ``at_time`` it does not use (a
        scenario's resolved form, ``/scenario_resolved``, is then what it was before ``at_time``)."""
        data = handler(self)
        if isinstance(data, dict):
            for key in ("at_trial", "at_time"):
                if data.get(key, 0) is None:
                    del data[key]
        return data

    @property
    def timed(self) -> bool:
        """Whether it applies at a simulated time (``at_time``) rather than before a trial."""
        return self.at_time is not None


def change_tick(change: ChangeBase, tick_seconds: float) -> int | float:
    """The tick of the run's clock at which timed ``change`` fires: ``round(at_time / tick_seconds)``
    (:data:`NEVER` for a time beyond every tick a float holds)."""
    ticks = change.at_time / tick_seconds  # type: ignore[operator]  # (a timed change: at_time is set)
    return round(ticks) if math.isfinite(ticks) else NEVER


def tick_time(ticks: int, tick_seconds: float) -> float:
    """``ticks`` of the clock in seconds: ``ticks x tick_seconds``, by a division where the tick is
    a whole fraction of a second (0.001, 1e-6: 700 ticks are 0.7 s, not 0.7000000000000001)."""
    per_second = round(1.0 / tick_seconds)
    if per_second >= 1 and per_second * tick_seconds == 1.0:
        return ticks / per_second
    return ticks * tick_seconds


class ChangeSchedule:
    """The changes still to apply, in the order they apply: ``at_trial``
    changes by trial (file order within one), timed changes by tick (file order
    at one tick).  ``next_tick``: the tick of the next pending timed change
    (:data:`NEVER` when none is pending): the kernel's timers compare with it."""

    def __init__(self, changes=(), after: int = 0, now: int = 0, tick_seconds: float | None = None):
        """``after``: the first trial still to run and ``now`` the clock then
        (a resumed run's world has the changes before it applied already: every
        ``at_trial`` below ``after``, and with ``after`` > 0 every timed change
        due by ``now``, which the run fired at or before its last action);
        ``tick_seconds``: the world's tick, which turns ``at_time`` into ticks
        (needed only when there are timed changes)."""
        indexed = list(enumerate(changes))
        trial = sorted(((i, c) for i, c in indexed if not c.timed), key=lambda item: item[1].at_trial)
        self._pending = [item for item in trial if item[1].at_trial >= after]
        timed = [(i, c) for i, c in indexed if c.timed]
        if timed and tick_seconds is None:
            raise ValueError("timed changes (at_time) need the world's tick_seconds")
        ticked = sorted((change_tick(c, tick_seconds), i, c) for i, c in timed)  # type: ignore[arg-type]
        self._timed = [item for item in ticked if not (after > 0 and item[0] <= now)]
        self.next_tick: float = self._timed[0][0] if self._timed else NEVER

    @property
    def timed(self) -> bool:
        """Whether a timed change is still pending (else ``next_tick`` is :data:`NEVER` for good)."""
        return bool(self._timed)

    def apply_due(self, world, trial: float, announce=None) -> None:
        """Apply every pending ``at_trial`` change with ``at_trial <= trial``, in
        order, and call ``announce(change, trial)`` after each (timed changes
        are left pending: :meth:`fire`).  A change the world refuses is a
        :class:`ScenarioError` whose key starts ``changes.<i>.``."""
        pending = self._pending
        while pending and pending[0][1].at_trial <= trial:
            index, change = pending.pop(0)
            _apply(world, index, change)
            if announce is not None:
                announce(change, trial)

    def fire(self, world, trial: int, now: int, announce=None) -> None:
        """Apply every pending change due in trial ``trial`` at tick ``now``:
        the ``at_trial`` ones with ``at_trial <= trial`` and the timed ones
        with a tick ``<= now``, in the order they came due (file order at one
        moment), and call ``announce(index, change, trial, now)`` after each
        (``index``: its place in ``[[changes]]``).  A change the world refuses
        is a :class:`ScenarioError` whose key starts ``changes.<i>.``."""
        due: list[tuple] = []  # (tick, trial, index, change): the moment it came due, then file order
        pending, timed = self._pending, self._timed
        while pending and pending[0][1].at_trial <= trial:
            index, change = pending.pop(0)
            due.append((now, change.at_trial, index, change))
        while timed and timed[0][0] <= now:
            tick, index, change = timed.pop(0)
            due.append((tick, trial, index, change))
        self.next_tick = timed[0][0] if timed else NEVER
        if len(due) > 1:
            due.sort(key=lambda item: item[:3])
        for _, _, index, change in due:
            _apply(world, index, change)
            if announce is not None:
                announce(index, change, trial, now)


def _apply(world, index: int, change: ChangeBase) -> None:
    try:
        world.apply_change(change)
    except ScenarioError as exc:
        raise ScenarioError(f"changes.{index}.{exc}") from None


def replay(world, changes, upto_trial: float = float("inf"), fired: Iterable[tuple[int, int]] | None = None) -> None:
    """Apply to ``world`` every change a run had applied by the end of trial
    ``upto_trial`` (all of them by default), in the order the run applied them.

    ``fired``: the run's record of the changes it applied, ``(index, trial)``
    pairs in the order they fired (a history's ``changes_fired``:
    :func:`ncs_des.history.reader.fired_changes`); those with ``trial <=
    upto_trial`` are applied.  Without it, the schedule decides: every
    ``at_trial`` change with ``at_trial <= upto_trial``, by trial (file order
    within one), and a timed change (``at_time``) only when ``upto_trial`` is
    infinite (validation applies every change), after the ``at_trial`` ones,
    by time: when a timed change fires depends on the run."""
    changes = list(changes)
    if fired is not None:
        for index, trial in fired:
            if trial <= upto_trial:
                _apply(world, int(index), changes[int(index)])
        return
    ChangeSchedule(changes, tick_seconds=1.0).apply_due(world, upto_trial)  # (the at_trial ones; no tick is used)
    if upto_trial == math.inf:
        for _, index, change in sorted((c.at_time, i, c) for i, c in enumerate(changes) if c.timed):
            _apply(world, index, change)
