"""The phototaxis task on the robot arena: what a trial is, for the kernel.

The arena (:mod:`.physics`) is the space and the sensors; this module makes
it a :class:`~ncs_des.kernel.world.TimedWorld` in one of two physics
(``[world] physics``):

* ``"events"`` (:class:`EventWorld`, the default; one tick is a
  microsecond): when an action starts, or its motion changes, the arena
  predicts the first contact along the robot's path; the world's event fires
  at it, in whichever stretch of the kernel's (up to the next sensor sample,
  time-out or trial limit) it falls.  Nothing is stepped: at a sample the
  pose is evaluated in closed form.
* ``"stepped"`` (:class:`SteppedWorld`; one tick is a millisecond): the
  reference, pymunk stepped at ``physics_dt_ms`` through each stretch.

Either way the reflex after a contact is a second event.

* A bump (wall, box, the unlit bumper) stops the robot, which reverses
  ``bump_reverse`` metres; that time belongs to the interrupted action.
* The goal (the lit bumper) pays ``reward``; the arena then switches the
  lights and turns the robot round (the "reverses and rotates by 180
  degrees" of section 7), which takes simulated time but belongs to no trial.
* Trial 0 starts at the arena's start pose; every later trial starts where
  the last one left the robot, so start orientations vary as in the paper.

The poses at each event of the current trial are kept for the optional
trajectory log (``record.trajectory_every``).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np

from ...errors import NcsError, ScenarioError
from ...kernel.outcomes import Cause, Outcome
from ...kernel.simulation import Observers, Plan, simulate
from ...kernel.world import TimedWorld
from .config import ArenaConfig, SetBox, SetLit, SwapInputs
from .events import EventArena
from .geometry import box_problem
from .physics import BUMPERS, FORWARD, Arena, clip_sharpness
from .scripted import ScriptedAgent
from .stepped import SteppedArena


class PhototaxisWorld(TimedWorld[ArenaConfig]):
    """World ``arena``: the paper's robot tasks (phototaxis, with the box).

    ``PhototaxisWorld(cfg)`` builds the world of ``cfg.physics``:
    :class:`EventWorld` or :class:`SteppedWorld`.  Public state: ``cfg`` and
    ``arena`` (the space and sensors, e.g. for drawing)."""

    kind = "arena"
    trusted = True
    Config = ArenaConfig
    changes = (SwapInputs, SetBox, SetLit)
    default_cache = 0  # real-valued inputs never repeat
    #: kernel ticks per simulated second
    TICKS_PER_SECOND: ClassVar[int]
    arena: Arena

    def __new__(cls, cfg: ArenaConfig):
        if cls is PhototaxisWorld:
            cls = EventWorld if cfg.physics == "events" else SteppedWorld
        return super().__new__(cls)

    def __init__(self, cfg: ArenaConfig):
        self.cfg = cfg
        self.n_inputs = self.arena.n_inputs
        self.n_actions = self.arena.n_actions
        self.controls = 1 if cfg.turn == "controlled" else 0  # the turn's sharpness
        per_ms = self.TICKS_PER_SECOND // 1000
        self.sample_ticks = cfg.sample_period_ms * per_ms
        self.max_action_ticks = cfg.max_action_ms * per_ms
        self.max_trial_ticks = int(round(cfg.max_trial_seconds * self.TICKS_PER_SECOND))
        self._placed = False
        self._poses: list[tuple] = []
        self._clock = 0  # ticks of the poses logged
        self._turning = [0, 0.0]  # with turn = "controlled": the trial's ticks of turning, and of sharpness x ticks

    @classmethod
    def from_config(cls, cfg: ArenaConfig, base_dir=None, rng=None) -> PhototaxisWorld:
        return PhototaxisWorld(cfg)

    @classmethod
    def takes_timed_changes(cls, cfg: ArenaConfig) -> bool:
        """The event arena applies a change at its simulated time (``at_time``); the stepped one between trials."""
        return cfg.physics == "events"

    # ------------------------------------------------------------ its state
    def save_state(self) -> dict:
        """``arena``: the arena (its ``save_state``); ``placed``: whether
        trial 0 has put the robot at its start pose.  The trial's own log
        (poses, turning) starts afresh at every reset."""
        return {"arena": self.arena.save_state(), "placed": self._placed}

    def load_state(self, state: dict) -> None:
        if not isinstance(state["placed"], bool):
            raise ValueError("placed: expected true or false")
        self.arena.load_state(state["arena"])
        self._placed = state["placed"]

    # --------------------------------------------------------- the surface
    def reset(self) -> np.ndarray:
        if not self._placed:
            self.arena.set_pose(*self.arena.start_pose())
            self._placed = True
        self._poses = []
        self._clock = 0
        self._turning = [0, 0.0]
        self._log(0)
        return self.observe()

    def observe(self) -> np.ndarray:
        return self.arena.sense()

    def _sharpness(self, controls) -> float | None:
        return turn_sharpness(controls) if self.controls else None

    def _turned(self, action: int, sharpness: float | None, ticks: int) -> None:
        """Count ``ticks`` of a controlled turn into the trial's mean sharpness."""
        if sharpness is not None and action != FORWARD:
            self._turning[0] += ticks
            self._turning[1] += ticks * clip_sharpness(sharpness)

    def trial_extras(self) -> dict:
        """The trajectory: ``(n, 4)`` rows of (seconds into the trial, x, y, heading); with
        ``turn = "controlled"``, ``turn_sharpness``: the time-weighted mean sharpness of the
        trial's left and right turns (NaN if it made none)."""
        extras: dict[str, Any] = {"trajectory": np.array(self._poses, dtype=np.float64)}
        if self.controls:
            ticks, weighted = self._turning
            extras["turn_sharpness"] = weighted / ticks if ticks else float("nan")
        return extras

    def _log(self, ticks: int) -> None:
        """Log the pose ``ticks`` after the last one logged."""
        self._clock += ticks
        x, y, heading = self.arena.pose
        self._poses.append((self._clock * self.tick_seconds, x, y, heading))  # as the kernel: ticks x tick_seconds

    # ------------------------------------------------------------- changes
    def apply_change(self, change) -> None:
        """``swap_inputs``, ``set_box`` or ``set_lit``."""
        if isinstance(change, SwapInputs):
            i, j = change.inputs
            for k in (i, j):
                if not 0 <= k < self.n_inputs:
                    raise ScenarioError(f"inputs: input {k} does not exist (this arena has {self.n_inputs} inputs)")
            self.arena.swap_inputs(i, j)
        elif isinstance(change, SetBox):
            centre = change.centre if change.centre is not None else self.arena.box_centre
            problem = box_problem(self.cfg.width, self.cfg.height, centre, self.cfg.box_size)
            if change.present and problem is not None:
                raise ScenarioError(f"centre: {problem}")
            self.arena.set_box(change.present, change.centre)
        else:
            self.arena.set_lit(change.light)

    def optimum(self) -> dict[str, float]:
        """``optimal_time``: the scripted controller's mean time to goal (seconds)
        in this arena with the box as it is now."""
        now = self.cfg.model_copy(update={"box": self.arena.box_present, "box_centre": self.arena.box_centre})
        return {"optimal_time": optimal_time(now)}


class SteppedWorld(PhototaxisWorld):
    """``physics = "stepped"``: the kernel's stretches run pymunk at
    ``physics_dt_ms`` (:class:`~.stepped.SteppedArena`); one tick is a
    millisecond and the kernel's timers fall on whole physics steps."""

    TICKS_PER_SECOND = 1000
    tick_seconds = 0.001  # 1 / TICKS_PER_SECOND
    arena: SteppedArena

    def __init__(self, cfg: ArenaConfig):
        self.arena = SteppedArena(cfg)
        super().__init__(cfg)
        self.dt = cfg.physics_dt_ms
        self.step_ticks = cfg.physics_dt_ms  # the kernel's timers fall on whole physics steps
        self._reflex = (0, 0)  # the last contact's reflex: (ticks it takes, ticks of it in the action)

    def act(self, env, action: int, ticks: int, controls=None):
        """Drive ``action`` for up to ``ticks`` (whole physics steps, at least
        one); return the event of the bump or the goal if the physics meets
        one in the stretch, firing at the contact, else None.  The reflex
        after it (:meth:`reflex`) is simulated here too.  With ``turn =
        "controlled"``, ``controls`` is ``(u,)``, the turn's sharpness in [0,
        1] (:meth:`~.physics.Arena.motion`)."""
        sharpness = self._sharpness(controls)
        taken, contact = self.arena.drive(action, max(1, ticks // self.dt), sharpness)
        duration = taken * self.dt
        self._turned(action, sharpness, duration)
        reflex = turnaround = 0
        if contact is Cause.BUMP:
            reflex = self.arena.bump_reflex() * self.dt
        self._log(duration + reflex)
        if contact is Cause.GOAL:  # after logging: the path ends at the bumper
            turnaround = self.arena.goal_reflex() * self.dt
        if contact is None:
            return None
        self._reflex = (reflex + turnaround, reflex)
        if contact is Cause.BUMP:
            return env.timeout(duration, value=Outcome(0.0, False, duration, Cause.BUMP))
        return env.timeout(duration, value=Outcome(self.cfg.reward, True, duration, Cause.GOAL))

    def reflex(self, env, outcome):
        """The bump's reversal (in the action) or the goal's turnaround (in no trial), as :meth:`act` simulated it."""
        lasts, in_action = self._reflex
        return env.timeout(lasts, value=in_action)


class EventWorld(PhototaxisWorld):
    """``physics = "events"``: contacts predicted and scheduled, the pose in
    closed form (:class:`~.events.EventArena`); one tick is a microsecond.

    A motion (the wheel speeds of an action) is started, and its first
    contact predicted, when an action starts and whenever the motion changes
    (the continuation stage changing the action at a sample, a reflex, a
    change of the arena); :meth:`act` then hands the kernel, for each of its
    stretches, the contact's event if the contact falls in that stretch.  A
    contact is scheduled on the first whole tick at or after its exact time;
    the robot stands at the exact contact pose."""

    TICKS_PER_SECOND = 1_000_000
    tick_seconds = 1e-6  # 1 / TICKS_PER_SECOND
    step_ticks = 1
    arena: EventArena

    def __init__(self, cfg: ArenaConfig):
        self.arena = EventArena(cfg)
        super().__init__(cfg)
        self._env: Any = None  # the clock of the action running
        self._moving: tuple | None = None  # (action, sharpness, speed, turn) of the motion, None at rest
        self._since = 0  # the tick the motion started at
        self._until = 0  # the tick up to which its contact was predicted (an action's longest from its start)
        self._contact: tuple[int, float, int] | None = None  # its first contact: (tick, seconds into it, shape type)
        self._trial_start: int | None = None  # the tick of the trial's first action

    def _ticks(self, seconds: float) -> int:
        """The whole ticks at or after ``seconds`` (a millionth of a tick of rounding tolerance)."""
        return max(0, math.ceil(seconds * self.TICKS_PER_SECOND - 1e-6))

    def reset(self) -> np.ndarray:
        if self._moving is not None:  # the last trial was cut at its limit: the robot stopped there
            self._settle(self._env.now)
        self._trial_start = None
        return super().reset()

    def save_state(self) -> dict:
        if self._moving is not None:
            self._settle(self._env.now)
        return super().save_state()

    def observe(self) -> np.ndarray:
        """The input at the current tick: the pose evaluated in closed form, logged."""
        if self._moving is not None:
            now = self._env.now
            self.arena.move((now - self._since) / self.TICKS_PER_SECOND)
            self._log_at(now)
        return self.arena.sense()

    def _log_at(self, tick: int) -> None:
        if self._trial_start is not None and tick - self._trial_start > self._clock:
            self._log(tick - self._trial_start - self._clock)

    def _settle(self, now: int) -> None:
        """End the current motion at tick ``now`` (the robot stands where it has taken it)."""
        if self._moving is not None:
            action, sharpness = self._moving[:2]
            self.arena.stop((now - self._since) / self.TICKS_PER_SECOND)
            self._turned(action, sharpness, now - self._since)
            self._log_at(now)
            self._moving = self._contact = None

    def act(self, env, action: int, ticks: int, controls=None):
        """Drive ``action`` through the kernel's coming stretch of ``ticks``:
        return the event of the predicted bump or goal if it falls in the
        stretch (at its tick), else None.  With ``turn = "controlled"``,
        ``controls`` is ``(u,)``, the turn's sharpness in [0, 1]."""
        now = env.now
        self._env = env
        if self._trial_start is None:
            self._trial_start = now
        sharpness = self._sharpness(controls)
        speed, turn = self.arena.motion(action, sharpness)
        moving = self._moving
        # a new motion when the wheels change, or the action on the same wheels (a turn at sharpness 0
        # after forward: the time of each is counted as its own action's, turn_sharpness), or the same
        # motion past its prediction's horizon (predicted afresh from here)
        if (moving is None or moving[0] != action or moving[2] != speed or moving[3] != turn
                or now + ticks > self._until):
            self._settle(now)
            seconds, kind = self.arena.start(speed, turn, self.max_action_ticks / self.TICKS_PER_SECOND)
            self._moving, self._since, self._until = (action, sharpness, speed, turn), now, now + self.max_action_ticks
            self._contact = None if seconds == math.inf else (now + self._ticks(seconds), seconds, kind)
        contact = self._contact
        if contact is None or contact[0] - now > ticks:
            return None
        delay = contact[0] - now
        if contact[2] == BUMPERS[self.arena.lit]:
            return env.timeout(delay, value=Outcome(self.cfg.reward, True, delay, Cause.GOAL))
        return env.timeout(delay, value=Outcome(0.0, False, delay, Cause.BUMP))

    def reflex(self, env, outcome):
        """At the contact: the bump's reversal (its ticks in the action) or the
        goal's turnaround (in no trial), each an event at its end."""
        tick, seconds, _ = self._contact or (env.now, 0.0, 0)
        action, sharpness = self._moving[:2] if self._moving is not None else (FORWARD, None)
        self.arena.stop(seconds)  # the exact contact pose
        self._turned(action, sharpness, tick - self._since)
        self._moving = self._contact = None
        self._log_at(tick)
        if outcome.cause is Cause.GOAL:  # the path ends at the bumper
            return env.timeout(self._ticks(self.arena.goal_reflex()), value=0)
        back = self._ticks(self.arena.bump_reflex())
        self._log_at(tick + back)
        return env.timeout(back, value=back)

    def trial_extras(self) -> dict:
        if self._moving is not None:  # a trial cut at its limit: the pose where it stopped
            self._settle(self._env.now)
        return super().trial_extras()

    def apply_change(self, change) -> None:
        """As :class:`PhototaxisWorld`'s; in the middle of an action the motion
        is ended at the change's tick, so that the next stretch predicts its
        contacts afresh."""
        if self._moving is not None:
            self._settle(self._env.now)
        super().apply_change(change)


def turn_sharpness(controls):
    """The one control of a ``turn = "controlled"`` action, its turn's
    sharpness; a one-line error when the learner gave none (or more)."""
    if controls is None or len(controls) != 1:
        raise NcsError("world.turn = \"controlled\": every action needs a turn sharpness from the learner "
                       "(learner.plugins.select_action = \"roulette_controls\", and "
                       "params.any_positive.controls = 1)")  # fmt: skip
    return controls[0]


#: optimal_time's answers by (the arena's config as JSON, trials, skip): the scripted run is a function
#: of them alone, and each run of a scenario (each segment of a resumed one) asks for it again
_optimal_times: dict[tuple[str, int, int], float] = {}


def optimal_time(cfg: ArenaConfig, trials: int = 20, skip: int = 1) -> float:
    """Mean simulated seconds from a trial's start to the goal under
    :class:`ScriptedAgent` in a fresh arena of ``cfg``, through the kernel's
    trial loop: a bump costs its reflex, the goal's turnaround (not counted)
    starts the next trial from where the robot is, and trial 0 starts at the
    start pose.  A trial cut at ``cfg.max_trial_seconds`` makes the result inf.

    The mean is over trials ``skip .. trials - 1``: trial 0's start is set by
    hand (head-on and symmetric, which costs the reactive controller ~49 s of
    bumping at a box corner), while every later trial starts from a goal
    turnaround, which is how every trial of the paper's robot starts.  Computed once per
    configuration in a process."""
    key = (cfg.model_dump_json(), trials, skip)
    if key not in _optimal_times:
        if len(_optimal_times) >= 256:
            _optimal_times.clear()
        _optimal_times[key] = _optimal_time(cfg, trials, skip)
    return _optimal_times[key]


def _optimal_time(cfg: ArenaConfig, trials: int, skip: int) -> float:
    world = PhototaxisWorld(cfg)
    ends = []
    observers = Observers(trial_end=lambda learner, record: ends.append((record["duration"], record["reached"])))
    simulate(world, ScriptedAgent(world.arena), Plan(trials=trials, max_steps_per_trial=2**62), observers=observers)
    if not all(reached for _, reached in ends):
        return math.inf
    total = sum(ticks for ticks, _ in ends[skip:])
    return total / world.TICKS_PER_SECOND / (trials - skip)
