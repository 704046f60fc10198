"""The yardstick for "near-optimal": a hand-written controller (its mean time
to goal through the kernel's own trial loop is the world's ``optimal_time``).

:func:`scripted_action` is stateless and reactive: phototaxis from the light
sensors and, with the box, avoidance from the IR rays.  :class:`ScriptedAgent`
plays it as an agent of :func:`ncs_des.kernel.simulation.simulate` that
chooses afresh at every sensor sample, and
:func:`ncs_des.worlds.arena.world.optimal_time` averages its trial times (it
lives with the world it builds: this module does not import the world).
"""

from __future__ import annotations

import numpy as np

from ...kernel.outcomes import StepContext
from .physics import FIXED_SHARPNESS, FORWARD, LEFT, RIGHT, Arena

#: the centre IR ray seeing something this near (metres from the robot's
#: edge) turns the robot towards the more open side
AVOID_AHEAD = 0.45
#: a side ray seeing something this near turns the robot away from it
AVOID_SIDE = 0.25
#: the robot turns towards the light only if the ray on that side is clear
#: this far: its flank, which no ray sees, must not swing into a corner
CLEAR_SIDE = 0.4
#: a light reading this high means the lit bumper is within about 1 m (the
#: default box is never that close to a light): what the IR sees is then the
#: goal, not an obstacle
GOAL_NEAR = 4.0


def _phototaxis(left: float, centre: float, right: float) -> int:
    """Forward when the centre sensor is the brightest, else towards the
    brighter side (left when all are dark: the light is behind)."""
    if centre > 0.0 and centre >= left and centre >= right:
        return FORWARD
    return LEFT if left >= right else RIGHT


def scripted_action(arena: Arena) -> int:
    """A hand-written good controller, the yardstick for the learner.

    Phototaxis from the light sensors; with the box present and the goal not
    yet near, avoidance from the IR rays first (distances rather than readings:
    the same information, in metres): something close ahead turns the robot
    towards the more open side, something close on one side turns it away, and
    it turns towards the light only once that side is clear.  Stateless and
    reactive, so a symmetric head-on approach to the box can cost a few bumps
    at a corner the rays do not see."""
    left, centre, right = arena.light_readings()
    towards_light = _phototaxis(left, centre, right)
    if not arena.box_present or max(left, centre, right) >= GOAL_NEAR:
        return towards_light
    ir_left, ir_centre, ir_right = arena.ir_distances()
    if ir_centre < AVOID_AHEAD:
        return LEFT if ir_left >= ir_right else RIGHT
    if ir_left < AVOID_SIDE:
        return RIGHT
    if ir_right < AVOID_SIDE:
        return LEFT
    if (towards_light == LEFT and ir_left < CLEAR_SIDE) or (towards_light == RIGHT and ir_right < CLEAR_SIDE):
        return FORWARD
    return towards_light



EMPTY = np.empty(0, dtype=np.int64)


class ScriptedAgent:
    """:func:`scripted_action` as an agent of the kernel's trial loop: it
    chooses an action at every decision and drops it at every sensor sample,
    so it chooses afresh each sample period.  It learns nothing."""

    covers = 0
    ga_events = 0

    def __init__(self, arena: Arena):
        self.arena = arena

    def decide(self, x, explore=True, trial=0, trial_time=0) -> StepContext:
        ctx = StepContext(x, explore, 0, trial, trial_time)
        ctx.match = ctx.match_actions = ctx.action_set = EMPTY
        ctx.action = scripted_action(self.arena)
        ctx.controls = (FIXED_SHARPNESS,)  # its turns are the fixed ones, whether or not the world takes a rate
        return ctx

    def continue_action(self, ctx, x) -> bool:
        return False

    def learn(self, ctx, outcome) -> None:
        pass

    def end_trial(self, ctx) -> None:
        pass

    def trial_fields(self) -> dict:
        return {}
