"""The robot arena's ``[world]`` keys and its change kinds."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from ...kernel.changes import ChangeBase
from ...kernel.world import WorldConfig
from ...strict import invalid
from .geometry import problems

Point = tuple[float, float]

#: the largest arena side, metres
MAX_SIZE = 1000.0
#: the largest physics step and sample period, milliseconds
MAX_PERIOD_MS = 60_000
#: the longest action, milliseconds (an hour)
MAX_ACTION_MS = 3_600_000
#: the longest trial, simulated seconds (about 11.6 days: 10^9 kernel ticks)
MAX_TRIAL_SECONDS = 1e6


class ArenaConfig(WorldConfig):
    """The robot arena of paper sections 7-9 on pymunk (metres, seconds, radians
    in code; degrees in files).  Light 0 is at the west end (x = 0), light 1 at
    the east end (x = width); each sits inside a curved bumper facing the arena.
    Values the paper gives are marked (paper); the rest are ours (docs/parameters.md)."""

    kind: Literal["arena"]
    width: float = Field(2.2, gt=0, le=MAX_SIZE, description="arena size x, metres (paper: 2.2)")
    height: float = Field(1.7, gt=0, le=MAX_SIZE, description="arena size y, metres (paper: 1.7)")
    box: bool = Field(False, description="the 0.4 m x 0.5 m box in the centre (paper: the obstacle task)")
    box_size: Point = Field((0.4, 0.5), description="box extent x, y in metres (paper: 0.4 x 0.5)")
    box_centre: Point | None = Field(None, description="box centre, metres; default the arena's centre")
    ir: bool = Field(False, description="the three IR readings are inputs too (6 inputs; paper: the obstacle task)")
    first_lit: Literal[0, 1] = Field(1, description="which light is on in trial 0 (0 west, 1 east)")
    bumper_radius: float = Field(0.2, gt=0, description="radius of the curved bumper around each light, metres")
    robot_radius: float = Field(0.12, gt=0, description="the robot's body is a disc of this radius, metres")
    wheel_base: float = Field(
        0.1, gt=0, description="distance between the driven wheels, metres (a turn's radius is 1.5 wheel bases)"
    )
    speed: float = Field(
        0.122, gt=0, description="wheel speed going forward, m/s (the paper's ~12 s optimum); a turn halves one wheel"
    )
    light_sensor_angles: tuple[float, float, float] = Field(
        (45.0, 0.0, -45.0), description="left, centre, right light sensor directions, degrees from heading"
    )
    light_range: float = Field(5.0, gt=0, description="light sensors read 0 beyond this distance, metres (paper: ~5 m)")
    ir_angles: tuple[float, float, float] = Field(
        (30.0, 0.0, -30.0), description="left, centre, right IR ray directions, degrees from heading"
    )
    ir_range: Point = Field((0.03, 3.0), description="IR effective range, metres (paper: 3 cm to 3 m)")
    ir_response: Literal["linear", "log"] = Field(
        "linear",
        description="IR reading between the range ends: linear in the distance, or in log(distance) (finer when near)",
    )
    physics: Literal["events", "stepped"] = Field(
        "events",
        description="events: contacts predicted in closed form and scheduled as events, the pose in closed form "
        "(one kernel tick is 1 us); stepped: pymunk stepped at physics_dt_ms (one tick is 1 ms), the reference",
    )
    physics_dt_ms: int = Field(10, ge=1, le=MAX_PERIOD_MS,
                               description="physics = \"stepped\": the fixed physics step, milliseconds")
    sample_period_ms: int = Field(100, ge=1, le=MAX_PERIOD_MS,
                                  description="sensors are sampled this often while an action runs")
    max_action_ms: int = Field(5000, ge=1, le=MAX_ACTION_MS, description="an action running this long times out")
    bump_reverse: float = Field(0.10, ge=0, le=MAX_SIZE,
                                description="after a bump the robot reverses this far, metres (paper: 10 cm)")
    max_trial_seconds: float = Field(300.0, gt=0, le=MAX_TRIAL_SECONDS,
                                     description="a trial not at the goal after this long ends unrewarded")
    reward: float = Field(1000.0, gt=0, le=1e100, description="external reward at the lit bumper (at most 1e100)")
    turn: Literal["fixed", "controlled"] = Field(
        "fixed",
        description="fixed: left and right turn at one rate (the paper); controlled: at a rate the "
                    "learner sets per action, "
        "a real value u in [0, 1] (inner wheel at speed x (1 - 2u): 0 straight, 0.25 the fixed turn, 1 on the spot)",
    )
    start_pose: tuple[float, float, float] | None = Field(
        None,
        description="trial 0 pose [x, y, heading degrees]; default: in front of the unlit light, facing the lit one"
    )

    @model_validator(mode="after")
    def _periods(self):
        stepped = self.physics == "stepped"
        if stepped and (self.sample_period_ms % self.physics_dt_ms or self.max_action_ms % self.physics_dt_ms):
            raise ValueError(
                f"sample_period_ms ({self.sample_period_ms}) and max_action_ms ({self.max_action_ms}) "
                f"must be multiples of physics_dt_ms ({self.physics_dt_ms})"
            )
        if not 0 < self.ir_range[0] < self.ir_range[1]:
            raise ValueError(f"ir_range needs 0 < min < max, got {list(self.ir_range)}")
        return self

    @model_validator(mode="after")
    def _geometry(self):
        """The arena as a whole: the robot and bumpers fit, the box lies inside, the start is free."""
        found = problems(self)
        if found:
            key, message = found[0]
            raise invalid((key,), message)
        return self


class SwapInputs(ChangeBase):
    """Swap two inputs of the learner (arena: the paper's left/right light swap is [0, 2])."""

    kind: Literal["swap_inputs"]
    inputs: tuple[int, int] = Field(description="0-based input indices; arena: 0-2 light L/C/R, 3-5 IR L/C/R")


class SetBox(ChangeBase):
    """Put the arena's box in, take it out, or move it."""

    kind: Literal["set_box"]
    present: bool = True
    centre: Point | None = Field(None, description="new centre, metres; default: where it was (or the centre)")


class SetLit(ChangeBase):
    """Switch which light is on at the start of this trial (0 west, 1 east)."""

    kind: Literal["set_lit"]
    light: Literal[0, 1]
