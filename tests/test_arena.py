"""The robot arena's physics and sensors (ncs_des.worlds.arena)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ncs_des.kernel.outcomes import Cause
from ncs_des.worlds.arena import FORWARD, LEFT, RIGHT, Arena, ArenaConfig, optimal_time
from ncs_des.worlds.arena.geometry import START_CLEARANCE


def arena(**kw) -> Arena:
    return Arena(ArenaConfig(kind="arena", **kw))


def turned(before: float, after: float) -> float:
    """Signed heading change, wrapped to [-pi, pi]."""
    return math.remainder(after - before, math.tau)


def steps_for(a: Arena, seconds: float) -> int:
    return round(seconds * 1000 / a.dt_ms)


# ------------------------------------------------------------------ light
def test_light_straight_ahead_reads_highest_on_the_centre_sensor():
    a = arena()
    a.set_pose(1.0, a.cfg.height / 2, 0.0)  # facing the lit east light
    left, centre, right = a.light_readings()
    assert centre > left and centre > right
    assert left == pytest.approx(right)


def test_light_off_to_the_left_reads_highest_on_the_left_sensor():
    a = arena()
    a.set_pose(1.0, a.cfg.height / 2, math.radians(-45))  # the light is 45 degrees to the left
    left, centre, right = a.light_readings()
    assert left > centre > right


@pytest.mark.parametrize("lit, dark_side, lit_side", [(1, 0, 2), (0, 2, 0)])
def test_only_the_lit_light_is_seen(lit, dark_side, lit_side):
    a = arena(first_lit=lit)
    a.set_pose(a.cfg.width / 2, a.cfg.height / 2, math.pi / 2)  # facing north: west light on the left
    readings = a.light_readings()
    assert readings[dark_side] == 0.0
    assert readings[lit_side] > 0.0


def test_light_readings_stay_in_range_and_fall_with_distance():
    a = arena()
    centres = []
    for x in np.linspace(1.9, 0.3, 9):
        a.set_pose(float(x), a.cfg.height / 2, 0.0)
        r = a.light_readings()
        assert np.all((r >= 0.0) & (r <= 5.0))
        centres.append(r[1])
    assert all(b < c for c, b in zip(centres, centres[1:], strict=False))
    short = arena(light_range=1.0)
    short.set_pose(0.5, short.cfg.height / 2, 0.0)  # 1.7 m from the light
    assert np.all(short.light_readings() == 0.0)


# --------------------------------------------------------------------- IR
def test_ir_sees_a_wall_at_its_distance_with_a_linear_reading():
    a = arena()
    a.set_pose(a.cfg.width - 1.0, 0.3, 0.0)  # facing the east wall, below the bumper
    d = a.ir_distances()
    assert d[1] == pytest.approx(1.0 - a.cfg.robot_radius, abs=1e-6)
    near, far = a.cfg.ir_range
    assert a.ir_readings()[1] == pytest.approx(5.0 * (far - d[1]) / (far - near))


def test_ir_log_response_at_known_distances():
    a = arena(ir_response="log")
    near, far = a.cfg.ir_range
    for gap in (0.1, 0.5, 1.5):
        a.set_pose(a.cfg.width - a.cfg.robot_radius - gap, 0.3, 0.0)
        assert a.ir_readings()[1] == pytest.approx(5.0 * math.log(far / gap) / math.log(far / near), rel=1e-6)
    # finer than the linear reading where obstacles matter: 0.1 m and 0.5 m differ by 1.75 instead of 0.67
    a.set_pose(a.cfg.width - a.cfg.robot_radius - 0.1, 0.3, 0.0)
    close = a.ir_readings()[1]
    a.set_pose(a.cfg.width - a.cfg.robot_radius - 0.5, 0.3, 0.0)
    assert close - a.ir_readings()[1] == pytest.approx(5.0 * math.log(5.0) / math.log(100.0), rel=1e-6)


def test_ir_reads_zero_when_nothing_is_in_range_and_five_when_very_near():
    a = arena(ir_range=(0.03, 0.5))
    a.set_pose(1.0, 0.5, 0.0)
    assert np.all(np.isinf(a.ir_distances()))
    assert np.all(a.ir_readings() == 0.0)
    a.set_pose(a.cfg.width - a.cfg.robot_radius - 0.01, 0.3, 0.0)  # 1 cm from the wall
    assert a.ir_readings()[1] == 5.0


# --------------------------------------------------------------- contacts
def test_driving_into_a_wall_bumps_and_the_reflex_backs_off_straight():
    a = arena()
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
    a = arena(first_lit=lit)
    a.set_pose(1.5, a.cfg.height / 2, 0.0)  # heading for the east bumper
    assert a.drive(FORWARD, 1000)[1] is expected


def test_goal_reflex_switches_the_lights_and_turns_round():
    a = arena()
    a.set_pose(1.5, a.cfg.height / 2, 0.0)
    assert a.drive(FORWARD, 1000)[1] is Cause.GOAL
    x, _, heading = a.pose
    used = a.goal_reflex()
    x2, _, heading2 = a.pose
    assert a.lit == 0 and used > 0
    assert abs(turned(heading, heading2)) == pytest.approx(math.pi, abs=1e-9)
    assert x - x2 == pytest.approx(a.cfg.bump_reverse, abs=0.003)


def test_a_reverse_stops_at_what_is_behind_and_then_driving_into_it_bumps():
    a = arena()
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


# ----------------------------------------------------------------- motion
def test_forward_keeps_heading_and_covers_speed_metres_a_second():
    a = arena()
    a.set_pose(0.6, 0.5, 0.3)
    assert a.drive(FORWARD, steps_for(a, 1.0)) == (100, None)
    x, y, heading = a.pose
    assert heading == 0.3
    assert math.hypot(x - 0.6, y - 0.5) == pytest.approx(a.cfg.speed, rel=0.01)
    assert a.steps == 100


@pytest.mark.parametrize("action, sign", [(LEFT, 1), (RIGHT, -1)])
def test_left_turns_counter_clockwise_and_right_clockwise(action, sign):
    a = arena()
    a.set_pose(1.1, 0.85, 0.0)
    a.drive(action, steps_for(a, 1.0))
    rate = 0.5 * a.cfg.speed / a.cfg.wheel_base  # one wheel at half speed
    x, y, heading = a.pose
    assert heading == pytest.approx(sign * rate, rel=1e-9)
    radius = 0.75 * a.cfg.speed / rate  # the arc's radius: forward speed / turn rate
    on_the_circle = (1.1 + radius * math.sin(rate), 0.85 + sign * radius * (1 - math.cos(rate)))
    assert (x, y) == pytest.approx(on_the_circle, abs=1e-6)


def test_start_pose_is_in_front_of_the_unlit_bumper_facing_the_lit_light():
    a = arena()
    cfg = a.cfg
    assert a.pose == pytest.approx((cfg.bumper_radius + cfg.robot_radius + START_CLEARANCE, cfg.height / 2, 0.0))
    west = arena(first_lit=0)
    assert west.pose[0] == pytest.approx(cfg.width - a.pose[0])
    assert abs(west.pose[2]) == pytest.approx(math.pi)
    given = arena(start_pose=(1.0, 0.4, 90.0))
    assert given.pose == pytest.approx((1.0, 0.4, math.pi / 2))


# ----------------------------------------------------------------- inputs
def test_sense_has_three_or_six_inputs():
    assert arena().sense().shape == (3,)
    six = arena(ir=True).sense()
    assert six.shape == (6,) and six.dtype == np.float64
    assert np.all((six >= 0.0) & (six <= 5.0))


def test_swap_inputs_swaps_the_left_and_right_light_inputs():
    a = arena()
    a.set_pose(1.0, a.cfg.height / 2, math.radians(-30))
    before = a.sense()
    assert before[0] != before[2]
    a.swap_inputs(0, 2)
    after = a.sense()
    assert (after[0], after[1], after[2]) == (before[2], before[1], before[0])


def test_set_box_adds_moves_and_removes_the_obstacle():
    a = arena()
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
def run_script(a: Arena) -> tuple:
    for k in range(120):
        taken, outcome = a.drive((FORWARD, LEFT, FORWARD, RIGHT, RIGHT)[k % 5], 10)
        if outcome is Cause.BUMP:
            a.bump_reflex()
        elif outcome is Cause.GOAL:
            a.goal_reflex()
    return a.pose, a.steps, a.lit


def test_the_same_actions_give_the_same_poses_bit_for_bit():
    first = run_script(arena(box=True))
    assert first == run_script(arena(box=True))
    assert first[1] > 1200  # bumps or a goal happened on the way


def test_optimal_time_is_plausible_and_longer_with_the_box():
    plain = optimal_time(ArenaConfig(kind="arena"), trials=6)
    boxed = optimal_time(ArenaConfig(kind="arena", box=True, ir=True), trials=6)
    assert 5.0 < plain < 30.0
    assert plain < boxed < 60.0


def test_the_arena_finaliser_detaches_every_shape_and_body_from_its_space():
    """What the collector runs before it frees pymunk's cycles in whatever
    order (a body freed under shapes still in the space crashes Chipmunk:
    pymunk issue #209, seen once in the suite)."""
    arena = Arena(ArenaConfig(kind="arena", box=True))
    space = arena.space
    shapes, bodies = list(space.shapes), list(space.bodies)
    assert len(shapes) > 1 and len(bodies) == 1 and all(x.space is space for x in shapes + bodies)
    arena.__del__()
    assert not space.shapes and not space.bodies and all(x.space is None for x in shapes + bodies)
