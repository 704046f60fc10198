"""The phototaxis task on the robot arena: what a trial is, for the kernel.

:class:`ncs_des.worlds.arena.Arena` is the physics and the sensors; this
module turns it into a world for the continuous-action kernel process
(:mod:`ncs_des.kernel.continuous`): one tick is a millisecond, a running
action is advanced to the next sensor sample, bump or goal, and each of
those is a SimPy event carrying an :class:`Outcome`.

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

import numpy as np

from ..errors import ScenarioError
from ..kernel.events import BUMP, GOAL, SENSOR_SAMPLE, Outcome
from .arena import Arena, optimal_time


class PhototaxisWorld:
    """World ``arena``: the paper's robot tasks (phototaxis, with the box)."""

    continuous = True
    default_cache = 0  # real-valued inputs never repeat
    tick_seconds = 0.001

    def __init__(self, cfg):
        self.cfg = cfg
        self.arena = Arena(cfg)
        self.n_inputs = self.arena.n_inputs
        self.n_actions = self.arena.n_actions
        self.dt = cfg.physics_dt_ms
        self.sample_ticks = cfg.sample_period_ms
        self.max_action_ticks = cfg.max_action_ms
        self.max_trial_ticks = int(round(cfg.max_trial_seconds * 1000))
        self._placed = False
        self._poses = []
        self._clock = 0  # ticks of the poses logged

    @classmethod
    def from_config(cls, cfg, base_dir=None, rng=None):
        return cls(cfg)

    # --------------------------------------------------------- the surface
    def reset(self) -> np.ndarray:
        if not self._placed:
            self.arena.set_pose(*self.arena.start_pose())
            self._placed = True
        self._poses = []
        self._clock = 0
        self._log(0)
        return self.observe()

    def observe(self) -> np.ndarray:
        return self.arena.sense()

    def advance(self, env, action: int, ticks: int):
        """Drive ``action`` for up to ``ticks`` (whole physics steps, at least
        one); the returned event fires when the stretch is over."""
        taken, what = self.arena.drive(action, max(1, ticks // self.dt))
        duration = taken * self.dt
        turnaround = 0
        if what == "bump":
            duration += self.arena.bump_reflex() * self.dt
            answer = Outcome(0.0, False, duration, BUMP)
        elif what == "goal":
            answer = Outcome(self.cfg.reward, True, duration, GOAL)
        else:
            answer = Outcome(0.0, False, duration, SENSOR_SAMPLE)
        self._log(duration)
        if what == "goal":  # after logging: the path ends at the bumper
            turnaround = self.arena.goal_reflex() * self.dt
        return env.timeout(duration + turnaround, value=answer)

    def trial_extras(self) -> dict:
        """Per-trial values beyond the kernel's: the trajectory, ``(n, 4)``
        rows of (seconds into the trial, x, y, heading)."""
        return {"trajectory": np.array(self._poses, dtype=np.float64)}

    def _log(self, ticks: int) -> None:
        self._clock += ticks
        x, y, heading = self.arena.pose
        self._poses.append((self._clock * self.tick_seconds, x, y, heading))

    # ------------------------------------------------------------- changes
    def apply_change(self, change) -> None:
        """``swap_inputs``, ``set_box`` or ``set_lit`` (the scenario refuses other kinds for an arena)."""
        kind = change.kind
        if kind == "swap_inputs":
            i, j = change.inputs
            for k in (i, j):
                if not 0 <= k < self.n_inputs:
                    raise ScenarioError(f"inputs: input {k} does not exist (this arena has {self.n_inputs} inputs)")
            self.arena.swap_inputs(i, j)
        elif kind == "set_box":
            self.arena.set_box(change.present, change.centre)
        else:  # set_lit
            self.arena.set_lit(change.light)

    def optimal_time(self, trials: int = 20) -> float:
        """The scripted controller's mean time to goal in this arena (seconds)."""
        return optimal_time(self.cfg, trials)
