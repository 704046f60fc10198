"""What a world and a plugin hand the kernel, checked: one set of checks for
:func:`~ncs_des.worlds.check_world` and for every run.

Each ``*_problem`` function returns None when a value keeps its contract,
else what was expected and what came (``"expected ..., got ..."``);
``check_world`` raises :class:`~ncs_des.worlds.WorldCheckError` with it and
a run stops with :class:`~ncs_des.errors.ContractBroken` (status 1, the
partial history kept), so what one refuses the other refuses.

A run calls them only when a cheap test fails (``type(a) is int`` and a
range for an action; the very ``Outcome`` object accepted last; an input's
type, shape and dtype by attribute), so a world or a plugin that keeps the
contract costs a few comparisons a step; a built-in world or plugin costs
none (it is called unchecked).  An input's finiteness is checked
when the match cache first sees it (:class:`~ncs_des.learner.Learner`): an
input it has seen is byte for byte one already checked.

:class:`CheckedWorld` is the kernel's side: the world of a run whose world
is not one of ours (:func:`checked_world`), each answer checked as it comes;
:func:`placed` names the world, the trial and the step of a breach.
"""

from __future__ import annotations

import math

import numpy as np
from simpy.events import URGENT, Event

from ..entrypoints import OWN_DIST, WORLD_GROUP, entry_points
from ..errors import ContractBroken
from .outcomes import Cause, Outcome

#: causes a world's ``perform`` may answer with (``STEP_LIMIT``: the world truncated the trial, as a Gymnasium
#: env does); the others are the kernel's or the learner's
MOVE_CAUSES = frozenset({Cause.ACTION_END, Cause.GOAL, Cause.BUMP, Cause.TIMEOUT, Cause.STEP_LIMIT})
F64 = np.dtype(np.float64)


def _show(value) -> str:
    if isinstance(value, np.ndarray):
        return np.array2string(value, threshold=8, edgeitems=3, max_line_width=10**6)
    text = repr(value)
    return text if len(text) <= 80 else text[:80] + "..."


def _is_int(value) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


# ---------------------------------------------------------------- a world's outputs
def observation_problem(x, n_inputs: int) -> str | None:
    """An input: a 1-D float numpy array of ``n_inputs`` finite values."""
    if not isinstance(x, np.ndarray):
        return f"expected a numpy array of shape ({n_inputs},), got {type(x).__name__} {_show(x)}"
    if x.shape != (n_inputs,):
        return f"expected shape ({n_inputs},) (n_inputs), got shape {x.shape}"
    if x.dtype.kind != "f":
        return f"expected a float array, got dtype {x.dtype}"
    if not np.isfinite(x).all():
        where = np.flatnonzero(~np.isfinite(x))
        return f"expected finite values, got {x[where[0]]} at index {where[0]} ({len(where)} of {n_inputs} not finite)"
    return None


def outcome_problem(out, allowed, elapsed=None) -> str | None:
    """An :class:`~ncs_des.kernel.outcomes.Outcome`: a finite reward, a bool
    ``terminated`` exactly when the cause is ``GOAL``, a duration of a whole number
    of ticks >= 1, a cause in ``allowed``.  ``elapsed``: ticks from the
    action's start to the event (None: not checked), at least the duration."""
    if not isinstance(out, Outcome):
        return f"expected an Outcome as the event's value, got {_show(out)}"
    reward, done, duration, cause = out
    if isinstance(reward, (bool, np.bool_)) or not isinstance(reward, (int, float)) or not math.isfinite(reward):
        return f"expected Outcome.reward a finite number, got {_show(reward)}"
    if not isinstance(done, (bool, np.bool_)):
        return f"expected Outcome.terminated a bool, got {_show(done)}"
    if not _is_int(duration) or duration < 1:
        return f"expected Outcome.duration a whole number of ticks >= 1, got {_show(duration)}"
    if not isinstance(cause, Cause) or cause not in allowed:
        return f"expected Outcome.cause one of {', '.join(sorted(allowed))}, got {_show(cause)}"
    if bool(done) != (cause is Cause.GOAL):
        return f"expected terminated True exactly when the cause is goal, got terminated {done} with cause {cause}"
    if elapsed is not None and elapsed < duration:
        return (f"expected the event to fire at least duration = {duration} ticks after the action started, "
                f"got {elapsed}")
    return None


#: causes of a timed world's own events (:meth:`~ncs_des.kernel.world.TimedWorld.act`)
CONTACT_CAUSES = frozenset({Cause.BUMP, Cause.GOAL})


def contact_problem(out, elapsed: int) -> str | None:
    """The value of a timed world's own event (``act``): an :class:`Outcome`
    with cause ``BUMP`` or ``GOAL``, a finite reward, ``terminated`` exactly
    at the goal, and a ``duration`` of 0 to ``elapsed`` whole ticks (the
    ticks from the stretch's start to the event)."""
    if not isinstance(out, Outcome):
        return f"expected an Outcome as the event's value, got {_show(out)}"
    if not _is_int(out.duration) or not 0 <= out.duration <= elapsed:
        return (f"expected Outcome.duration the whole ticks from the stretch's start to the event, 0 .. {elapsed}, "
                f"got {_show(out.duration)}")
    return outcome_problem(out._replace(duration=1), CONTACT_CAUSES)


def reflex_problem(value, elapsed: int) -> str | None:
    """The value of a timed world's ``reflex`` event: the whole ticks of the
    reflex that belong to the action, 0 to ``elapsed`` (those the clock ran)."""
    if not _is_int(value) or not 0 <= value <= elapsed:
        return f"expected the reflex's ticks in the action, a whole number 0 .. {elapsed}, got {_show(value)}"
    return None


def extras_problem(extras) -> str | None:
    """``trial_extras()``: a dict."""
    return None if isinstance(extras, dict) else f"expected a dict, got {type(extras).__name__}"


# ---------------------------------------------------------------- a plugin's outputs
def action_problem(action, n_actions: int) -> str | None:
    """An action: an integer ``0 .. n_actions - 1`` (a Python or numpy int, not a bool)."""
    if not _is_int(action) or not 0 <= action < n_actions:
        return f"expected an action, an integer 0 .. {n_actions - 1}, got {_show(action)}"
    return None


def bounds(values: np.ndarray) -> tuple:
    """``(min, max)`` of a non-empty integer array: in Python for a few values
    (a GA's two parents: a third of numpy's two reductions), else numpy's."""
    if values.size <= 64:
        listed = values.ravel().tolist()
        return min(listed), max(listed)
    return values.min(), values.max()


def rows_problem(rows, size: int, n: int | None = None) -> str | None:
    """Rows of the rule-base: a 1-D integer array of values ``0 .. size - 1``
    (``n`` of them when given)."""
    if not isinstance(rows, np.ndarray) or rows.ndim != 1 or (rows.dtype.kind not in "iu" and len(rows)):
        shape = f" of shape {rows.shape} and dtype {rows.dtype}" if isinstance(rows, np.ndarray) else ""
        return f"expected a 1-D integer array of rows, got {type(rows).__name__}{shape} {_show(rows)}"
    count = len(rows)
    if n is not None and count != n:
        return f"expected {n} rows, got {count}"
    if count:
        low, high = bounds(rows)
        if low < 0 or high >= size:
            return f"expected rows 0 .. {size - 1} (the rule-base), got {_show(rows)}"
    return None


def count_problem(value) -> str | None:
    """A count (``ncs_discover``'s GA invocations): None or an integer >= 0."""
    if value is not None and (not _is_int(value) or value < 0):
        return f"expected a whole number >= 0 (or None), got {_show(value)}"
    return None


def flag_problem(value) -> str | None:
    """A yes or no (``ncs_continue``): a bool."""
    return None if isinstance(value, (bool, np.bool_)) else f"expected True or False, got {_show(value)}"


def array_problem(value, shape: tuple, kinds: str, what: str) -> str | None:
    """A numpy array of ``shape`` whose dtype kind is one of ``kinds``."""
    if not isinstance(value, np.ndarray):
        return f"expected {what}, a numpy array of shape {shape}, got {type(value).__name__} {_show(value)}"
    if value.shape != shape:
        return f"expected {what} of shape {shape}, got shape {value.shape}"
    if value.dtype.kind not in kinds:
        return f"expected {what} of an {'integer' if kinds == 'iu' else 'float'} dtype, got dtype {value.dtype}"
    return None


def advocacy_problem(acts, shape: tuple, n_actions: int) -> str | None:
    """``ncs_match``'s answer: an integer array of ``shape``, values ``-1 .. n_actions - 1``."""
    problem = array_problem(acts, shape, "iu", "advocated actions")
    if problem is None and acts.size:
        low, high = bounds(acts)
        if low < -1 or high >= n_actions:
            return f"expected advocated actions -1 .. {n_actions - 1}, got values from {low} to {high}"
    return problem


# ---------------------------------------------------------------- the kernel's side
def world_label(world) -> str:
    """``world 'kind' (module.Class, package P)``: who a world's breach is blamed on."""
    cls = type(world)
    kind = getattr(world, "kind", "?")
    package = ""
    try:
        dists = {d.dist for d in entry_points(WORLD_GROUP) if d.name == kind and d.obj is cls}
        if cls.__module__.startswith("ncs_des.") and getattr(cls, "kind", None) == kind:
            dists.add(OWN_DIST)  # a built-in kind (the world registry's table)
        package = f", package {dists.pop()}" if len(dists) == 1 else ""
    except Exception:  # noqa: BLE001 - naming the culprit must not hide the breach
        pass
    return f"world {kind!r} ({cls.__module__}.{cls.__qualname__}{package})"


def placed(exc: ContractBroken, world, trial: int, step: int) -> ContractBroken:
    """``exc`` with where it happened: ``at trial T after S steps`` (the trial
    0-based, S the steps the world had answered in it), blamed on ``world``
    when no plugin is named."""
    if exc.where:
        return exc
    return ContractBroken(exc.what, exc.who or world_label(world), f" at trial {trial} after {step} steps")


def trusted(world) -> bool:
    """Whether ``world``'s answers are this package's own arithmetic (its class
    says :attr:`~.world.World.trusted` and is one of ours, not a subclass from
    elsewhere): the kernel then calls it as it is, unchecked."""
    cls = type(world)
    return bool(getattr(cls, "trusted", False)) and cls.__module__.startswith("ncs_des.")


def checked_world(world):
    """``world`` as the trial loop calls it: itself if :func:`trusted`, else a
    :class:`CheckedWorld` around it."""
    return world if trusted(world) else CheckedWorld(world)


class CheckedWorld:
    """``world`` with each answer checked as it comes, behind the same methods
    and attributes (read through to ``world``).

    ``reset`` and ``observe`` return the input once it keeps its contract
    (:func:`observation_problem`; the cheap test first: type, shape, dtype
    and a finite sum).  ``perform``, ``act`` and ``reflex`` return an event
    that fires with the world's event, at the same tick and before anything
    else due then, once its value is checked (:func:`outcome_problem` with the
    ticks since the call, :func:`contact_problem`, :func:`reflex_problem`).
    A breach raises :class:`~ncs_des.errors.ContractBroken`, from the method
    or, for an event, in the process that waits on it; the trial loop then
    names the world, the trial and the step (:func:`placed`)."""

    def __init__(self, world):
        self.world = world
        self._shape = (world.n_inputs,)
        # the last two Outcome objects accepted (a maze's move and its meal): immutable, so the same object is the
        # same answer
        self._ok = self._ok_before = None

    def __getattr__(self, name: str):
        return getattr(self.world, name)

    def reset(self):
        return self._observation(self.world.reset(), "reset")

    def observe(self):
        return self._observation(self.world.observe(), "observe")

    def perform(self, env, action: int):
        return self._event(env, self.world.perform(env, action), "perform", self._outcome)

    def act(self, env, action: int, ticks: int, **controls):
        event = self.world.act(env, action, ticks, **controls)
        return None if event is None else self._event(env, event, "act", _contact)

    def reflex(self, env, outcome):
        return self._event(env, self.world.reflex(env, outcome), "reflex", _reflex)

    def _observation(self, x, method: str):
        if not (type(x) is np.ndarray and x.shape == self._shape and x.dtype is F64
                and math.isfinite(sum(x.tolist()))):  # fmt: skip
            problem = observation_problem(x, self.world.n_inputs)  # (a finite sum may overflow: this passes it)
            if problem is not None:
                raise ContractBroken(f"{method}() returned a bad observation: {problem}")
        return x

    def _event(self, env, event, method: str, check):
        if not isinstance(event, Event):
            raise ContractBroken(f"{method}() returned {type(event).__name__}, expected a SimPy event "
                                 "(e.g. env.timeout)")
        return Checked(env, event, check)

    def _outcome(self, out, elapsed: int):
        if (out is self._ok or out is self._ok_before) and type(out) is Outcome and elapsed >= out.duration:
            return out
        problem = outcome_problem(out, MOVE_CAUSES, elapsed)
        if problem is not None:
            raise ContractBroken(f"perform() answered a bad outcome: {problem}")
        if out is not self._ok:
            self._ok, self._ok_before = out, self._ok
        return out


def _contact(out, elapsed: int):
    problem = contact_problem(out, elapsed)
    if problem is not None:
        raise ContractBroken(f"act() answered a bad event: {problem}")
    return out


def _reflex(value, elapsed: int):
    problem = reflex_problem(value, elapsed)
    if problem is not None:
        raise ContractBroken(f"reflex() answered a bad event: {problem}")
    return value


class Checked(Event):
    """A world's event, checked: fires (urgently, so before any other event due
    at that tick) with the world's event's value once ``check(value, ticks
    since the call)`` returns it, or fails with what ``check`` raised (or with
    the world's event's own failure)."""

    def __init__(self, env, event: Event, check):
        super().__init__(env)
        self._check, self._called = check, env.now
        if event.processed:  # an event already past: its value is there now
            self._arrived(event)
        else:
            event.callbacks.append(self._arrived)

    def _arrived(self, event: Event) -> None:
        if event.ok:
            try:
                self._value, self._ok = self._check(event.value, self.env.now - self._called), True
            except ContractBroken as exc:
                self._value, self._ok = exc, False
        else:
            event.defused = True
            self._value, self._ok = event.value, False
        if not self._ok:  # delivered to a process that waits on it; dropped if none does (a stretch's abandoned event)
            self.defused = True
        self.env.schedule(self, URGENT)
