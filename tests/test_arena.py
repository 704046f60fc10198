"""The robot arena's physics and sensors (ncs_des.worlds.arena), in both physics: the event arena
(``physics = "events"``, motion in closed form, contacts predicted) and the stepped reference
(``physics = "stepped"``, pymunk stepped at ``physics_dt_ms``).  The sensors, the turns and
determinism are one property for both; the contacts are tested for each in its own terms (the
stepped arena's physics steps and pressed contacts, the event arena's exact contact times)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ncs_des.kernel.outcomes import Cause
from ncs_des.worlds.arena import FORWARD, LEFT, RIGHT, Arena, ArenaConfig, EventArena, SteppedArena, optimal_time
from ncs_des.worlds.arena.geometry import START_CLEARANCE
from ncs_des.worlds.arena.physics import BUMPERS, WALL

PHYSICS = ("events", "stepped")
both = pytest.mark.parametrize("physics", PHYSICS)


def arena(physics: str = "events", **kw) -> Arena:
    cfg = ArenaConfig(kind="arena", physics=physics, **kw)
    return EventArena(cfg) if physics == "events" else SteppedArena(cfg)


def stepped(**kw) -> SteppedArena:
    return SteppedArena(ArenaConfig(kind="arena", physics="stepped", **kw))


def events(**kw) -> EventArena:
    return EventArena(ArenaConfig(kind="arena", **kw))


def drive_for(a: EventArena, action: int, seconds: float, sharpness=None) -> tuple[float, int | None]:
    """Drive the event arena's ``action`` for ``seconds`` or to its first contact:
    ``(seconds driven, the contact's shape type or None)``; the robot stands there."""
    contact, kind = a.start(*a.motion(action, sharpness))
    if contact <= seconds:
        a.stop(contact)
        return contact, kind
    a.stop(seconds)
    return seconds, None


def steps_for(a: SteppedArena, seconds: float) -> int:
    return round(seconds * 1000 / a.dt_ms)


def drive(a: Arena, action: int, seconds: float) -> None:
    """Drive ``action`` for ``seconds`` in either arena (no contact expected)."""
    if isinstance(a, SteppedArena):
        assert a.drive(action, steps_for(a, seconds)) == (steps_for(a, seconds), None)
    else:
        assert drive_for(a, action, seconds) == (seconds, None)


def turned(before: float, after: float) -> float:
    """Signed heading change, wrapped to [-pi, pi]."""
    return math.remainder(after - before, math.tau)


# ------------------------------------------------------------------ light
@both
def test_light_straight_ahead_reads_highest_on_the_centre_sensor(physics):
    a = arena(physics)
    a.set_pose(1.0, a.cfg.height / 2, 0.0)  # facing the lit east light
    left, centre, right = a.light_readings()
    assert centre > left and centre > right
    assert left == pytest.approx(right)


@both
def test_light_off_to_the_left_reads_highest_on_the_left_sensor(physics):
    a = arena(physics)
    a.set_pose(1.0, a.cfg.height / 2, math.radians(-45))  # the light is 45 degrees to the left
    left, centre, right = a.light_readings()
    assert left > centre > right


@pytest.mark.parametrize("lit, dark_side, lit_side", [(1, 0, 2), (0, 2, 0)])
@both
def test_only_the_lit_light_is_seen(physics, lit, dark_side, lit_side):
    a = arena(physics, first_lit=lit)
    a.set_pose(a.cfg.width / 2, a.cfg.height / 2, math.pi / 2)  # facing north: west light on the left
    readings = a.light_readings()
    assert readings[dark_side] == 0.0
    assert readings[lit_side] > 0.0


@both
def test_light_readings_stay_in_range_and_fall_with_distance(physics):
    a = arena(physics)
    centres = []
    for x in np.linspace(1.9, 0.3, 9):
        a.set_pose(float(x), a.cfg.height / 2, 0.0)
        r = a.light_readings()
        assert np.all((r >= 0.0) & (r <= 5.0))
        centres.append(r[1])
    assert all(b < c for c, b in zip(centres, centres[1:], strict=False))
    short = arena(physics, light_range=1.0)
    short.set_pose(0.5, short.cfg.height / 2, 0.0)  # 1.7 m from the light
    assert np.all(short.light_readings() == 0.0)


# --------------------------------------------------------------------- IR
@both
def test_ir_sees_a_wall_at_its_distance_with_a_linear_reading(physics):
    a = arena(physics)
    a.set_pose(a.cfg.width - 1.0, 0.3, 0.0)  # facing the east wall, below the bumper
    d = a.ir_distances()
    assert d[1] == pytest.approx(1.0 - a.cfg.robot_radius, abs=1e-6)
    near, far = a.cfg.ir_range
    assert a.ir_readings()[1] == pytest.approx(5.0 * (far - d[1]) / (far - near))


@both
def test_ir_log_response_at_known_distances(physics):
    a = arena(physics, ir_response="log")
    near, far = a.cfg.ir_range
    for gap in (0.1, 0.5, 1.5):
        a.set_pose(a.cfg.width - a.cfg.robot_radius - gap, 0.3, 0.0)
        assert a.ir_readings()[1] == pytest.approx(5.0 * math.log(far / gap) / math.log(far / near), rel=1e-6)
    # finer than the linear reading where obstacles matter: 0.1 m and 0.5 m differ by 1.75 instead of 0.67
    a.set_pose(a.cfg.width - a.cfg.robot_radius - 0.1, 0.3, 0.0)
    close = a.ir_readings()[1]
    a.set_pose(a.cfg.width - a.cfg.robot_radius - 0.5, 0.3, 0.0)
    assert close - a.ir_readings()[1] == pytest.approx(5.0 * math.log(5.0) / math.log(100.0), rel=1e-6)


@both
def test_ir_reads_zero_when_nothing_is_in_range_and_five_when_very_near(physics):
    a = arena(physics, ir_range=(0.03, 0.5))
    a.set_pose(1.0, 0.5, 0.0)
    assert np.all(np.isinf(a.ir_distances()))
    assert np.all(a.ir_readings() == 0.0)
    a.set_pose(a.cfg.width - a.cfg.robot_radius - 0.01, 0.3, 0.0)  # 1 cm from the wall
    assert a.ir_readings()[1] == 5.0


# --------------------------------------------------------------- contacts
# The stepped reference: contacts found after the physics step that overlaps (pymunk's arbiters)
def test_driving_into_a_wall_bumps_and_the_reflex_backs_off_straight():
    a = stepped()
    a.set_pose(1.5, 0.3, 0.0)
    taken, outcome = a.drive(FORWARD, 1000)
    assert outcome is Cause.BUMP and taken < 1000
    x, _, heading = a.pose
    gap = a.cfg.width - a.cfg.robot_radius - x
    assert gap <= 0.0  # touching
    used = a.bump_reflex()
    x2, _, heading2 = a.pose
    assert used > 0 and heading2 == heading
    assert (a.cfg.width - a.cfg.robot_radius - x2) - gap == pytest.approx(a.cfg.bump_reverse, abs=0.003)


@pytest.mark.parametrize("lit, expected", [(1, Cause.GOAL), (0, Cause.BUMP)])
def test_the_lit_bumper_is_the_goal_the_unlit_one_a_bump(lit, expected):
    a = stepped(first_lit=lit)
    a.set_pose(1.5, a.cfg.height / 2, 0.0)  # heading for the east bumper
    assert a.drive(FORWARD, 1000)[1] is expected


def test_goal_reflex_switches_the_lights_and_turns_round():
    a = stepped()
    a.set_pose(1.5, a.cfg.height / 2, 0.0)
    assert a.drive(FORWARD, 1000)[1] is Cause.GOAL
    x, _, heading = a.pose
    used = a.goal_reflex()
    x2, _, heading2 = a.pose
    assert a.lit == 0 and used > 0
    assert abs(turned(heading, heading2)) == pytest.approx(math.pi, abs=1e-9)
    assert x - x2 == pytest.approx(a.cfg.bump_reverse, abs=0.003)


def test_a_reverse_stops_at_what_is_behind_and_then_driving_into_it_bumps():
    a = stepped()
    r = a.cfg.robot_radius
    touching = a.cfg.width - r
    a.set_pose(touching - 0.05, 0.3, math.pi)  # its back 5 cm from the east wall
    full = a.bump_reflex()
    assert a.pose[0] == pytest.approx(touching, abs=0.002)  # stopped there, not pushed into the wall
    assert full < math.ceil(a.cfg.bump_reverse / (a.cfg.speed * a.dt_ms / 1000))
    a.set_pose(touching - 0.05, 0.3, math.pi)
    a.goal_reflex()  # reverses into the wall, then turns to face it
    assert a.pose[0] == pytest.approx(touching, abs=0.002)
    assert a.pose[2] == pytest.approx(0.0, abs=1e-9)
    assert a.drive(FORWARD, 10) == (1, Cause.BUMP)  # pushing into it is a contact, though none began


# The event arena: each contact at its exact time, the robot at the exact contact pose.  The
# defaults: a 2.2 m x 1.7 m arena, a robot of radius 0.12 m at 0.122 m/s, wheel base 0.1 m,
# bumpers of radius 0.2 m round lights on the end walls (apex 0.2 m in), a 0.1 m reversal.
def test_the_event_arena_meets_a_wall_at_the_exact_time_and_backs_off_straight():
    a = events()
    a.set_pose(1.5, 0.3, 0.0)  # facing the east wall below the bumper: the robot's edge 0.58 m from it
    seconds, kind = a.start(a.cfg.speed, 0.0)
    assert kind == WALL and seconds == pytest.approx((2.2 - 0.12 - 1.5) / 0.122, rel=1e-12)
    a.stop(seconds)
    assert a.pose == pytest.approx((2.2 - 0.12, 0.3, 0.0), abs=1e-12)  # touching, not into it
    assert a.bump_reflex() == pytest.approx(0.1 / 0.122, rel=1e-12)  # the reversal: bump_reverse / speed
    assert a.pose == pytest.approx((2.2 - 0.12 - 0.1, 0.3, 0.0), abs=1e-12)
    assert a.pose[2] == 0.0  # straight back: the heading untouched


@pytest.mark.parametrize("lit", [1, 0])
def test_the_event_arena_meets_the_east_bumper_at_its_apex(lit):
    """On the mid line the bumper's apex vertex (x = 2.2 - 0.2) is the first point the
    robot meets, lit or not (the world makes the lit one the goal)."""
    a = events(first_lit=lit)
    a.set_pose(1.5, a.cfg.height / 2, 0.0)
    seconds, kind = a.start(a.cfg.speed, 0.0)
    assert kind == BUMPERS[1] and seconds == pytest.approx((2.0 - 0.12 - 1.5) / 0.122, rel=1e-12)


def test_the_event_goal_reflex_switches_the_lights_reverses_and_turns_round():
    a = events()
    a.set_pose(1.5, a.cfg.height / 2, 0.0)
    seconds, kind = a.start(a.cfg.speed, 0.0)
    assert kind == BUMPERS[a.lit]
    a.stop(seconds)
    x, _, heading = a.pose
    used = a.goal_reflex()
    x2, y2, heading2 = a.pose
    # back 0.1 m at 0.122 m/s, then half a turn with the wheels at +-0.122 m/s: pi x 0.1 / (2 x 0.122) s
    assert a.lit == 0 and used == pytest.approx(0.1 / 0.122 + math.pi * 0.1 / (2 * 0.122), rel=1e-12)
    assert abs(turned(heading, heading2)) == pytest.approx(math.pi, abs=1e-12)
    assert (x - x2, y2) == pytest.approx((0.1, a.cfg.height / 2), abs=1e-12)


def test_the_event_reverse_stops_at_what_is_behind_and_then_driving_into_it_is_a_contact_at_once():
    a = events()
    touching = a.cfg.width - a.cfg.robot_radius
    a.set_pose(touching - 0.05, 0.3, math.pi)  # its back 5 cm from the east wall
    assert a.bump_reflex() == pytest.approx(0.05 / 0.122, rel=1e-9)  # half the reversal, then the wall
    assert a.pose[0] == pytest.approx(touching, abs=1e-12)
    a.set_pose(touching - 0.05, 0.3, math.pi)
    used = a.goal_reflex()  # reverses into the wall, then turns to face it
    assert used == pytest.approx(0.05 / 0.122 + math.pi * 0.1 / (2 * 0.122), rel=1e-9)
    assert a.pose == pytest.approx((touching, 0.3, 0.0), abs=1e-12)
    assert a.start(a.cfg.speed, 0.0) == (0.0, WALL)  # touching what it faces: the contact is now
    assert a.start(-a.cfg.speed, 0.0)[0] > 0.0  # backing away from it is free


def test_an_event_turn_meets_the_wall_where_its_circle_does():
    """Turning right from (1.1, 0.3) heading east: a circle of radius 1.5 x 0.1 m round (1.1, 0.15)
    at 0.61 rad/s; the centre's height 0.15 + 0.15 cos(phi) falls to the radius 0.12 at
    cos(phi) = -0.2, after acos(-0.2) / 0.61 s."""
    a = events()
    a.set_pose(1.1, 0.3, 0.0)
    seconds, kind = a.start(*a.motion(RIGHT))
    assert kind == WALL and seconds == pytest.approx(math.acos(-0.2) / 0.61, rel=1e-12)
    a.stop(seconds)
    x, y, heading = a.pose
    assert y == pytest.approx(0.12, abs=1e-12) and heading == pytest.approx(-math.acos(-0.2), abs=1e-12)
    assert x == pytest.approx(1.1 + 0.15 * math.sin(math.acos(-0.2)), abs=1e-12)


# ----------------------------------------------------------------- motion
def test_forward_keeps_heading_and_covers_speed_metres_a_second():
    a = stepped()
    a.set_pose(0.6, 0.5, 0.3)
    assert a.drive(FORWARD, steps_for(a, 1.0)) == (100, None)
    x, y, heading = a.pose
    assert heading == 0.3
    assert math.hypot(x - 0.6, y - 0.5) == pytest.approx(a.cfg.speed, rel=0.01)
    assert a.steps == 100


def test_the_event_arena_forward_covers_exactly_speed_metres_a_second():
    a = events()
    a.set_pose(0.6, 0.5, 0.3)
    assert drive_for(a, FORWARD, 1.0) == (1.0, None)
    x, y, heading = a.pose
    assert heading == 0.3
    assert math.hypot(x - 0.6, y - 0.5) == pytest.approx(a.cfg.speed, rel=1e-12)


@pytest.mark.parametrize("action, sign", [(LEFT, 1), (RIGHT, -1)])
@both
def test_left_turns_counter_clockwise_and_right_clockwise(physics, action, sign):
    a = arena(physics)
    a.set_pose(1.1, 0.85, 0.0)
    drive(a, action, 1.0)
    rate = 0.5 * a.cfg.speed / a.cfg.wheel_base  # one wheel at half speed
    x, y, heading = a.pose
    assert heading == pytest.approx(sign * rate, rel=1e-9)
    radius = 0.75 * a.cfg.speed / rate  # the arc's radius: forward speed / turn rate
    on_the_circle = (1.1 + radius * math.sin(rate), 0.85 + sign * radius * (1 - math.cos(rate)))
    assert (x, y) == pytest.approx(on_the_circle, abs=1e-6 if physics == "stepped" else 1e-12)


@both
def test_start_pose_is_in_front_of_the_unlit_bumper_facing_the_lit_light(physics):
    a = arena(physics)
    cfg = a.cfg
    assert a.pose == pytest.approx((cfg.bumper_radius + cfg.robot_radius + START_CLEARANCE, cfg.height / 2, 0.0))
    west = arena(physics, first_lit=0)
    assert west.pose[0] == pytest.approx(cfg.width - a.pose[0])
    assert abs(west.pose[2]) == pytest.approx(math.pi)
    given = arena(physics, start_pose=(1.0, 0.4, 90.0))
    assert given.pose == pytest.approx((1.0, 0.4, math.pi / 2))


# ----------------------------------------------------------------- inputs
@both
def test_sense_has_three_or_six_inputs(physics):
    assert arena(physics).sense().shape == (3,)
    six = arena(physics, ir=True).sense()
    assert six.shape == (6,) and six.dtype == np.float64
    assert np.all((six >= 0.0) & (six <= 5.0))


@both
def test_swap_inputs_swaps_the_left_and_right_light_inputs(physics):
    a = arena(physics)
    a.set_pose(1.0, a.cfg.height / 2, math.radians(-30))
    before = a.sense()
    assert before[0] != before[2]
    a.swap_inputs(0, 2)
    after = a.sense()
    assert (after[0], after[1], after[2]) == (before[2], before[1], before[0])


@both
def test_set_box_adds_moves_and_removes_the_obstacle(physics):
    a = arena(physics)
    a.set_pose(0.4, a.cfg.height / 2, 0.0)
    r = a.cfg.robot_radius
    bumper_apex = a.cfg.width - a.cfg.bumper_radius
    assert a.ir_distances()[1] == pytest.approx(bumper_apex - 0.4 - r, abs=1e-6)
    a.set_box(True)
    west_face = a.cfg.width / 2 - a.cfg.box_size[0] / 2
    assert a.ir_distances()[1] == pytest.approx(west_face - 0.4 - r, abs=1e-6)
    a.set_box(True, centre=(1.5, a.cfg.height / 2))
    assert a.ir_distances()[1] == pytest.approx(1.5 - a.cfg.box_size[0] / 2 - 0.4 - r, abs=1e-6)
    a.set_box(False)
    assert a.ir_distances()[1] == pytest.approx(bumper_apex - 0.4 - r, abs=1e-6)


# --------------------------------------------------------- determinism etc
def run_script(a: SteppedArena) -> tuple:
    for k in range(120):
        taken, outcome = a.drive((FORWARD, LEFT, FORWARD, RIGHT, RIGHT)[k % 5], 10)
        if outcome is Cause.BUMP:
            a.bump_reflex()
        elif outcome is Cause.GOAL:
            a.goal_reflex()
    return a.pose, a.steps, a.lit


def run_event_script(a: EventArena) -> tuple:
    """:func:`run_script` in the event arena: each drive 0.1 s or to its contact, then the reflex."""
    contacts = 0
    for k in range(120):
        _, kind = drive_for(a, (FORWARD, LEFT, FORWARD, RIGHT, RIGHT)[k % 5], 0.1)
        if kind is not None:
            contacts += 1
            if kind == BUMPERS[a.lit]:
                a.goal_reflex()
            else:
                a.bump_reflex()
    return a.pose, contacts, a.lit


def test_the_same_actions_give_the_same_poses_bit_for_bit():
    first = run_script(stepped(box=True))
    assert first == run_script(stepped(box=True))
    assert first[1] > 1200  # bumps or a goal happened on the way


def test_the_same_event_actions_give_the_same_poses_bit_for_bit():
    first = run_event_script(events(box=True))
    assert first == run_event_script(events(box=True))
    assert first[1] > 0  # bumps or a goal happened on the way


@both
def test_optimal_time_is_plausible_and_longer_with_the_box(physics):
    plain = optimal_time(ArenaConfig(kind="arena", physics=physics), trials=6)
    boxed = optimal_time(ArenaConfig(kind="arena", physics=physics, box=True, ir=True), trials=6)
    assert 5.0 < plain < 30.0
    assert plain < boxed < 60.0


def test_the_event_arenas_optimal_time_is_the_straight_run_between_the_bumpers():
    """From trial 1 on, every trial starts at a goal's turnaround: 0.1 m back from one bumper's apex,
    facing the other's, 2.2 - 2 x 0.2 m away; the robot drives straight to it, 1.8 - 0.1 - 2 x 0.12 =
    1.46 m at 0.122 m/s, its contact on the first whole microsecond."""
    ticks = math.ceil(1.46 / 0.122 * 1_000_000)
    assert optimal_time(ArenaConfig(kind="arena"), trials=6) == pytest.approx(ticks / 1_000_000, abs=1e-9)


@both
def test_the_arena_finaliser_detaches_every_shape_and_body_from_its_space(physics):
    """What the collector runs before it frees pymunk's cycles in whatever
    order (a body freed under shapes still in the space crashes Chipmunk:
    pymunk issue #209, seen once in the suite)."""
    arena_ = arena(physics, box=True)
    space = arena_.space
    shapes, bodies = list(space.shapes), list(space.bodies)
    assert len(shapes) > 1 and len(bodies) == 1 and all(x.space is space for x in shapes + bodies)
    arena_.__del__()
    assert not space.shapes and not space.bodies and all(x.space is None for x in shapes + bodies)
