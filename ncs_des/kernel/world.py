"""The world interface: everything the kernel, the learner and the history see of a world.

A world kind is a subclass of :class:`World` (or, when its actions last, of
:class:`TimedWorld`) that sets the class attributes and implements the
methods; :func:`ncs_des.worlds.check_world` checks an instance against this
contract.  The kernel drives a :class:`World` one event per action
(``perform``) and a :class:`TimedWorld` stretch by stretch (``advance``);
that is the only difference the kernel makes between them.

Inputs are 1-D float arrays of ``n_inputs`` values that the world does not
change after returning them (the learner keys its match cache on them);
actions are integers ``0 .. n_actions - 1``.
"""

from __future__ import annotations

from typing import ClassVar, Generic, Self, TypeVar

import numpy as np

from ..strict import Strict
from .changes import ChangeBase


class WorldConfig(Strict):
    """The ``[world]`` table: a world kind's ``Config`` derives from it and
    narrows ``kind`` to a ``Literal`` of its own name."""

    kind: str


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
    #: input width and number of actions (set by each instance)
    n_inputs: int
    n_actions: int

    @classmethod
    def from_config(cls, cfg: C, base_dir, rng: np.random.Generator) -> Self:
        """A world from its validated ``[world]`` table; ``base_dir`` resolves
        relative paths, ``rng`` is the run's world stream."""
        raise NotImplementedError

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
    """A world whose actions last (the robot arena): the kernel runs an action
    stretch by stretch, each stretch one event ending at the next sensor
    sample, bump or goal, until the action ends."""

    #: ticks between sensor samples of a running action
    sample_ticks: int
    #: an action running this many ticks times out
    max_action_ticks: int
    #: a trial not at the goal after this many ticks is truncated
    max_trial_ticks: int
    #: real values an action takes besides its index (e.g. a turn rate); 0: none
    controls: int = 0

    def advance(self, env, action: int, ticks: int, controls=None):
        """Run ``action`` for up to ``ticks``: a SimPy event whose value is an
        :class:`~ncs_des.kernel.outcomes.Outcome` for the stretch, with cause
        ``SENSOR_SAMPLE`` (the stretch ran out), ``BUMP`` or ``GOAL``.  A
        bump's reflex time is inside ``duration``; time the goal's reflex
        takes is on the event but in no trial.  ``controls``: the action's
        ``controls`` real values, passed (by keyword) only when the world
        has some."""
        raise NotImplementedError
