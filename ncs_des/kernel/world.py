"""The world interface: everything the kernel, the learner and the history see of a world.

A world kind is a subclass of :class:`World` (or, when its actions last, of
:class:`TimedWorld`) that sets the class attributes and implements the
methods; :func:`ncs_des.worlds.check_world` checks an instance against this
contract.  The kernel drives a :class:`World` one event per action
(``perform``) and a :class:`TimedWorld` stretch by stretch, waiting on the
first of its own timers and the world's events (``act``, ``reflex``); that
is the only difference the kernel makes between them.  A run's SimPy
environment comes from the world (``clock``): a world on a real robot runs
in wall-clock time.

Inputs are 1-D float arrays of ``n_inputs`` values that the world does not
change after returning them (the learner keys its match cache on them);
actions are integers ``0 .. n_actions - 1``.
"""

from __future__ import annotations

from typing import ClassVar, Generic, NamedTuple, Self, TypeVar

import numpy as np
import simpy

from ..strict import Strict
from .changes import ChangeBase


class WorldConfig(Strict):
    """The ``[world]`` table: a world kind's ``Config`` derives from it and
    narrows ``kind`` to a ``Literal`` of its own name."""

    kind: str


class MoveTable(NamedTuple):
    """A world of one-tick moves as tables (:meth:`World.move_table`), for a
    learner that takes a trial's moves in one compiled call.  States are
    numbered ``0 ..``: ``inputs[state]`` is the input read there (a
    ``(states, n_inputs)`` float64 array), ``targets[state, action]`` the
    state a move leads to (``(states, n_actions)`` int64; the state itself
    where the move is blocked), or -1 where it reaches the goal, which ends
    the trial, pays ``goal_reward`` and leaves the agent where it was.  Every
    other move pays nothing and ends as ``Cause.ACTION_END``."""

    inputs: np.ndarray
    targets: np.ndarray
    goal_reward: float


#: a world kind's ``Config`` (for type checkers: ``class GridWorld(World[GridConfig])``)
C = TypeVar("C", bound=WorldConfig)


class World(Generic[C]):
    """A world whose every action is one event (a grid move).

    Generic in its ``Config`` for type checkers: a kind derives from
    ``World[ItsConfig]`` (and sets ``Config = ItsConfig``), so that the
    class methods take that model.

    A world is checkpointed between two trials by :meth:`save_state` and
    resumed by :meth:`load_state` on a world built afresh from the same
    scenario and seed: the pair must give a world that goes on exactly as
    the original.  The state is data, never objects (a checkpoint runs no
    code when read)."""

    #: the ``[world] kind`` that selects it
    kind: ClassVar[str]
    #: the model of its ``[world]`` table (a :class:`WorldConfig`; the class ``C`` stands for)
    Config: ClassVar[type[WorldConfig]]
    #: the change kinds it accepts in ``[[changes]]`` (:class:`ChangeBase` models)
    changes: ClassVar[tuple[type[ChangeBase], ...]] = ()
    #: simulated seconds per kernel tick
    tick_seconds: ClassVar[float] = 1.0
    #: distinct inputs worth caching the rule-base's answers for (0: inputs never repeat; an instance may set its own)
    default_cache: int = 0
    #: what a trial ends at, as reports name it ("steps to food"; stored as the history's ``goal_name``)
    goal_name: ClassVar[str] = "goal"
    #: checkpoint the run after every trial, whatever ``record.checkpoint_every`` says (a robot: its link may be
    #: lost mid-trial, and the run then keeps its last trial boundary)
    checkpoints_every_trial: ClassVar[bool] = False
    #: its answers are this package's own arithmetic, tested as such: a run calls it unchecked (a kind from a
    #: package, or a subclass of a built-in kind defined elsewhere, runs behind :class:`~.guard.CheckedWorld`)
    trusted: ClassVar[bool] = False
    #: input width and number of actions (set by each instance)
    n_inputs: int
    n_actions: int

    @classmethod
    def from_config(cls, cfg: C, base_dir, rng: np.random.Generator) -> Self:
        """A world from its validated ``[world]`` table; ``base_dir`` resolves
        relative paths, ``rng`` is the run's world stream."""
        raise NotImplementedError

    @classmethod
    def takes_timed_changes(cls, cfg: C) -> bool:
        """Whether a world of ``cfg`` takes changes at simulated times
        (``[[changes]] at_time``, :mod:`.changes`) besides those between trials
        (``at_trial``).  Default False: a scenario with an ``at_time`` change for
        it is refused.  A world that says True is driven on as the kernel applies
        a change at its tick, mid-action: a :class:`TimedWorld` gets a new
        :meth:`TimedWorld.act` of the same action from that tick on (its
        contacts predicted again), so its state may change between two stretches."""
        return False

    @classmethod
    def input_files(cls, cfg: C, base_dir) -> list:
        """The files a world of ``cfg`` reads (a run refuses to write over them)."""
        return []

    @classmethod
    def embed(cls, cfg: C, base_dir) -> C:
        """``cfg`` with the content of every file it names held in it, so that
        the validated scenario (a history's ``/scenario_resolved``) rebuilds
        the world without reading a path.  Called once, when a scenario is
        loaded; ``base_dir`` None: no folder may be read (only built-ins).
        A world that reads no files returns ``cfg``."""
        return cfg

    def save_state(self) -> dict:
        """Everything of this world, between two trials, that the rest of the run
        depends on and that a world built afresh by :meth:`from_config` (same
        scenario, same run's world stream) does not already have: its random
        stream's ``rng.bit_generator.state``, the changes applied, positions.

        Returns a dict of data values only (:mod:`ncs_des.runs.statedata`):
        ``None``, bools, ints, floats, strs, lists, str-keyed dicts and numpy
        arrays of numbers; no objects.  A run refuses, before its first trial,
        a world whose state does not round-trip through :meth:`load_state`."""
        raise NotImplementedError

    def load_state(self, state: dict) -> None:
        """Take back a :meth:`save_state` (lists where it gave tuples) into this
        world, freshly built from the same scenario and seed and not yet reset.
        ``state`` comes from a file: raise ``ValueError`` (or ``KeyError``,
        ``TypeError``) on anything but a state this world kind saves."""
        raise NotImplementedError

    def reset(self) -> np.ndarray:
        """Start a trial; return the first input."""
        raise NotImplementedError

    def observe(self) -> np.ndarray:
        """The current input (after an action that did not end the trial)."""
        raise NotImplementedError

    def clock(self, initial_time: int = 0) -> simpy.Environment:
        """The SimPy environment a run of this world runs in, its clock at
        ``initial_time`` ticks: a plain (as-fast-as-possible)
        ``simpy.Environment`` unless the world's time is someone else's (a
        robot over a link: ``simpy.rt.RealtimeEnvironment``)."""
        return simpy.Environment(initial_time=initial_time)

    def close(self) -> None:
        """Let go of what the world holds outside this process (a robot's
        link: the robot is stopped); called once when a run of it ends,
        however it ends.  Default: nothing."""

    def move_table(self) -> MoveTable | None:
        """This world as it is now as a :class:`MoveTable`, if its actions are
        moves of one tick with no other effect (the grid), else None (the
        default).  The trial loop then lets a learner that can (the
        kernel's :class:`~.agent.Mover`) take the moves from the table, and
        tells the world where they left it (:meth:`enter_state`); it asks
        again after a change."""
        return None

    def move_state(self) -> int:
        """The current state's number in :meth:`move_table` (after ``reset``)."""
        raise NotImplementedError

    def enter_state(self, state: int) -> None:
        """Stand in state ``state`` of :meth:`move_table`, as the moves taken from it left the world."""
        raise NotImplementedError

    def perform(self, env, action: int):
        """Perform ``action``: a SimPy event whose value is an
        :class:`~ncs_des.kernel.outcomes.Outcome` and which fires ``duration``
        ticks later."""
        raise NotImplementedError

    def apply_change(self, change: ChangeBase) -> None:
        """Apply a scheduled change of one of :attr:`changes`.  A change that
        cannot apply raises :class:`~ncs_des.errors.ScenarioError` whose
        message starts with the change's own key (``to: ...``)."""
        raise NotImplementedError

    def trial_extras(self) -> dict:
        """Per-trial values for the trial record beyond the kernel's (e.g. the
        arena's ``trajectory``); called when a trial ends."""
        return {}

    def optimum(self) -> dict[str, float]:
        """This world's yardsticks as it is now (e.g. ``optimal_steps``),
        stored as history attributes."""
        return {}


class TimedWorld(World[C]):
    """A world whose actions last (the robot arena, a robot over a link).

    The kernel runs an action as a sequence of stretches.  Each stretch it
    waits on the first of its own timers -- the next sensor sample, the
    action's time-out, the trial's time limit, one SimPy timeout at the
    earliest of them, on a whole number of :attr:`step_ticks` -- and of the
    world's own event from :meth:`act`: a bump or the goal, which the world
    triggers itself (the arena's physics predicts when; a link delivers it
    when it comes).  After a bump or the goal the kernel waits on the
    world's :meth:`reflex`.  At a sample the continuation stage keeps or
    drops the action.  A timed change (``[[changes]] at_time``, for a world
    whose :meth:`~World.takes_timed_changes` says so) that comes due first
    ends the stretch too: the kernel applies it and calls :meth:`act` again
    with the same action and controls for the rest of the way to its timer."""

    #: ticks between sensor samples of a running action
    sample_ticks: int
    #: an action running this many ticks times out
    max_action_ticks: int
    #: a trial not at the goal after this many ticks is truncated
    max_trial_ticks: int
    #: real values an action takes besides its index (e.g. a turn rate); 0: none
    controls: int = 0
    #: the world's own time step: the kernel's timers fall on whole steps of
    #: it (at least one step), e.g. the arena's physics step
    step_ticks: int = 1

    def act(self, env, action: int, ticks: int, controls=None) -> simpy.Event | None:
        """Drive ``action`` for the coming stretch of ``ticks`` ticks (to the
        kernel's next timer, or to the next timed change; a whole number of
        :attr:`step_ticks`).  The next stretch of the same action may follow a
        change the kernel applied in between (:meth:`World.apply_change`): what
        this call predicted of the stretch ends with it.

        Return the world's own event of the stretch: a SimPy event that the
        world triggers when the robot bumps or reaches the goal, valued an
        :class:`~ncs_des.kernel.outcomes.Outcome` with cause ``BUMP`` or
        ``GOAL`` whose ``duration`` is the ticks from the stretch's start to
        the contact (0 to ``ticks``); or None when the world knows that none
        comes in the stretch.  An event that has not fired when the kernel's
        timer does is abandoned (a world on a link may hand the same pending
        event to the next stretch).  A world event at the same tick as the
        timer wins.  ``controls``: the action's ``controls`` real values,
        passed (by keyword) only when the world has some.  The stretches of
        one action may change ``action`` (the continuation stage)."""
        raise NotImplementedError

    def reflex(self, env, outcome) -> simpy.Event:
        """The robot's own reflex after the bump or goal ``outcome`` of
        :meth:`act` (bump: stop and reverse; goal: the lights switch, the
        robot reverses and turns round): an event that fires when the reflex
        is over, valued the whole number of its ticks that belong to the
        action (the bump's reversal; 0 for the goal's turnaround, which is in
        no trial)."""
        return env.timeout(0, value=0)
