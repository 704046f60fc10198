"""The phototaxis task on the robot arena: what a trial is, for the kernel.

:class:`~ncs_des.worlds.arena.physics.Arena` is the physics and the sensors;
this module makes it a :class:`~ncs_des.kernel.world.TimedWorld`: one tick is a
millisecond.  For each stretch of a running action (up to the kernel's next
timer) the physics predicts whether the robot bumps or reaches the goal;
if it does, the world's event fires at the contact, and the reflex after it
is a second event.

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
from typing import Any

import numpy as np

from ...errors import NcsError, ScenarioError
from ...kernel.outcomes import Cause, Outcome
from ...kernel.simulation import Observers, Plan, simulate
from ...kernel.world import TimedWorld
from .config import ArenaConfig, SetBox, SetLit, SwapInputs
from .geometry import box_problem
from .physics import FORWARD, Arena, clip_sharpness
from .scripted import ScriptedAgent


class PhototaxisWorld(TimedWorld[ArenaConfig]):
    """World ``arena``: the paper's robot tasks (phototaxis, with the box).
    Public state: ``cfg`` and ``arena`` (the physics, e.g. for drawing)."""

    kind = "arena"
    Config = ArenaConfig
    changes = (SwapInputs, SetBox, SetLit)
    default_cache = 0  # real-valued inputs never repeat
    TICKS_PER_SECOND = 1000
    tick_seconds = 0.001  # 1 / TICKS_PER_SECOND

    def __init__(self, cfg: ArenaConfig):
        self.cfg = cfg
        self.arena = Arena(cfg)
        self.n_inputs = self.arena.n_inputs
        self.n_actions = self.arena.n_actions
        self.controls = 1 if cfg.turn == "controlled" else 0  # the turn's sharpness
        self.dt = cfg.physics_dt_ms
        self.step_ticks = cfg.physics_dt_ms  # the kernel's timers fall on whole physics steps
        self.sample_ticks = cfg.sample_period_ms
        self.max_action_ticks = cfg.max_action_ms
        self.max_trial_ticks = int(round(cfg.max_trial_seconds * self.TICKS_PER_SECOND))
        self._placed = False
        self._poses: list[tuple] = []
        self._clock = 0  # ticks of the poses logged
        self._turning = [0, 0.0]  # with turn = "controlled": the trial's ticks of turning, and of sharpness x ticks
        self._reflex = (0, 0)  # the last contact's reflex: (ticks it takes, ticks of it in the action)

    @classmethod
    def from_config(cls, cfg: ArenaConfig, base_dir=None, rng=None) -> PhototaxisWorld:
        return cls(cfg)

    # ------------------------------------------------------------ its state
    def save_state(self) -> dict:
        """``arena``: the physics (:meth:`~.physics.Arena.save_state`); ``placed``:
        whether trial 0 has put the robot at its start pose.  The trial's own
        log (poses, turning) starts afresh at every reset."""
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

    def act(self, env, action: int, ticks: int, controls=None):
        """Drive ``action`` for up to ``ticks`` (whole physics steps, at least
        one); return the event of the bump or the goal if the physics meets
        one in the stretch, firing at the contact, else None.  The reflex
        after it (:meth:`reflex`) is simulated here too.  With ``turn =
        "controlled"``, ``controls`` is ``(u,)``, the turn's sharpness in [0,
        1] (:meth:`~.physics.Arena.motion`)."""
        taken, contact, reflex, turnaround = self._drive(action, ticks, controls)
        if contact is None:
            return None
        self._reflex = (reflex + turnaround, reflex)
        if contact is Cause.BUMP:
            return env.timeout(taken, value=Outcome(0.0, False, taken, Cause.BUMP))
        return env.timeout(taken, value=Outcome(self.cfg.reward, True, taken, Cause.GOAL))

    def reflex(self, env, outcome):
        """The bump's reversal (in the action) or the goal's turnaround (in no trial), as :meth:`act` simulated it."""
        lasts, in_action = self._reflex
        return env.timeout(lasts, value=in_action)

    def advance(self, env, action: int, ticks: int, controls=None):
        """The stretch as one event (the older interface, for callers that
        want it): :meth:`act` and :meth:`reflex` together, the bump's reflex
        inside ``duration``, the goal's turnaround on the event only."""
        taken, contact, reflex, turnaround = self._drive(action, ticks, controls)
        if contact is Cause.BUMP:
            answer = Outcome(0.0, False, taken + reflex, Cause.BUMP)
        elif contact is Cause.GOAL:
            answer = Outcome(self.cfg.reward, True, taken, Cause.GOAL)
        else:
            answer = Outcome(0.0, False, taken, Cause.SENSOR_SAMPLE)
        return env.timeout(taken + reflex + turnaround, value=answer)

    def _drive(self, action: int, ticks: int, controls) -> tuple[int, Cause | None, int, int]:
        """Run the physics of one stretch: ``(ticks driven, contact or None,
        ticks of the bump's reversal, ticks of the goal's turnaround)``; the
        pose is logged at the contact's end (after a bump's reversal, at the
        bumper for the goal)."""
        sharpness = turn_sharpness(controls) if self.controls else None
        taken, contact = self.arena.drive(action, max(1, ticks // self.dt), sharpness)
        duration = taken * self.dt
        if sharpness is not None and action != FORWARD:
            self._turning[0] += duration
            self._turning[1] += duration * clip_sharpness(sharpness)
        reflex = turnaround = 0
        if contact is Cause.BUMP:
            reflex = self.arena.bump_reflex() * self.dt
        self._log(duration + reflex)
        if contact is Cause.GOAL:  # after logging: the path ends at the bumper
            turnaround = self.arena.goal_reflex() * self.dt
        return duration, contact, reflex, turnaround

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
        self._clock += ticks
        x, y, heading = self.arena.pose
        self._poses.append((self._clock * self.tick_seconds, x, y, heading))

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


def turn_sharpness(controls):
    """The one control of a ``turn = "controlled"`` action, its turn's
    sharpness; a one-line error when the learner gave none (or more)."""
    if controls is None or len(controls) != 1:
        raise NcsError("world.turn = \"controlled\": every action needs a turn sharpness from the learner "
                       "(learner.plugins.select_action = \"roulette_controls\", and "
                       "params.any_positive.controls = 1)")  # fmt: skip
    return controls[0]


def optimal_time(cfg: ArenaConfig, trials: int = 20, skip: int = 1) -> float:
    """Mean simulated seconds from a trial's start to the goal under
    :class:`ScriptedAgent` in a fresh arena of ``cfg``, through the kernel's
    trial loop: a bump costs its reflex, the goal's turnaround (not counted)
    starts the next trial from where the robot is, and trial 0 starts at the
    start pose.  A trial cut at ``cfg.max_trial_seconds`` makes the result inf.

    The mean is over trials ``skip .. trials - 1``: trial 0's start is set by
    hand (head-on and symmetric, which costs the reactive controller ~49 s of
    bumping at a box corner), while every later trial starts from a goal
    turnaround, which is how every trial of the paper's robot starts."""
    world = PhototaxisWorld(cfg)
    ends = []
    observers = Observers(trial_end=lambda learner, record: ends.append((record["duration"], record["reached"])))
    simulate(world, ScriptedAgent(world.arena), Plan(trials=trials, max_steps_per_trial=2**62), observers=observers)
    if not all(reached for _, reached in ends):
        return math.inf
    total = sum(ticks for ticks, _ in ends[skip:])
    return total / PhototaxisWorld.TICKS_PER_SECOND / (trials - skip)
