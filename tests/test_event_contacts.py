"""The event arena's contacts: hand-computed drives, and the stepped arena as the reference.

The event arena (``physics = "events"``) predicts the first contact of the
robot's disc in closed form; the stepped arena (``physics = "stepped"``)
finds it after the pymunk step in which the disc first overlaps a shape.
So the event contact is never after the stepped one and at most one
physics step before it, and the two poses there are within one step's
travel (``speed x physics_dt``: 1.22 mm by default).
"""

from __future__ import annotations

import math

import pytest
import simpy
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

from ncs_des.kernel.outcomes import Cause
from ncs_des.worlds.arena import BUMPERS, FORWARD, LEFT, RIGHT, ArenaConfig, PhototaxisWorld
from ncs_des.worlds.arena.contacts import Enclosure, Group, Motion, first_contact, segment
from ncs_des.worlds.arena.events import EventArena
from ncs_des.worlds.arena.physics import COLLISION_SLOP
from ncs_des.worlds.arena.stepped import SteppedArena

R = 0.12  # the default robot radius
SPEED = 0.122  # the default forward speed


def cfg(**kw) -> ArenaConfig:
    return ArenaConfig(kind="arena", **kw)


def distance_to(seg, x: float, y: float) -> float:
    ux, uy = seg.bx - seg.ax, seg.by - seg.ay
    t = min(max(((x - seg.ax) * ux + (y - seg.ay) * uy) / (ux * ux + uy * uy), 0.0), 1.0)
    return math.hypot(x - seg.ax - t * ux, y - seg.ay - t * uy)


def clearance(arena: EventArena) -> float:
    """The gap between the robot's disc and the nearest wall or segment of the arena (negative: overlap)."""
    x, y, _ = arena.pose
    walls, groups = arena.obstacles()
    nearest = min(x - walls.x0, walls.x1 - x, y - walls.y0, walls.y1 - y,
                  *(distance_to(s, x, y) for g in groups for s in g.segments))
    return nearest - arena.cfg.robot_radius


def inside_box(c: ArenaConfig, arena, x: float, y: float) -> bool:
    (cx, cy), (sx, sy) = arena.box_centre, c.box_size
    return arena.box_present and abs(x - cx) < sx / 2 + c.robot_radius and abs(y - cy) < sy / 2 + c.robot_radius


# ------------------------------------------------------------ by hand
@pytest.mark.parametrize("heading, wall_gap", [(0.0, "east"), (math.pi, "west"), (math.pi / 2, "north"),
                                               (-math.pi / 2, "south")])
def test_a_straight_drive_at_a_wall_stops_at_distance_minus_radius_over_speed(heading, wall_gap):
    c = cfg()
    arena = EventArena(c)
    x, y = 1.0, 0.3  # clear of both bumpers (y 0.65 to 1.05) on every one of the four headings
    distance = {"east": c.width - x, "west": x, "north": c.height - y, "south": y}[wall_gap]
    arena.set_pose(x, y, heading)
    seconds, kind = arena.start(*arena.motion(FORWARD))
    assert seconds == pytest.approx((distance - R) / SPEED, abs=1e-12)
    assert kind == 2  # WALL
    arena.stop(seconds)
    assert clearance(arena) == pytest.approx(0.0, abs=1e-12)


def test_the_lit_bumper_is_the_goal_and_the_unlit_one_a_bump():
    c = cfg()
    arena = EventArena(c)
    lx, ly = arena.light_positions[1]  # east, lit in trial 0
    arena.set_pose(1.0, ly, 0.0)  # on the mid line facing east: meets the bumper's apex chord
    seconds, kind = arena.start(*arena.motion(FORWARD))
    assert kind == BUMPERS[1] == BUMPERS[arena.lit]
    # the bumper is a 16-chord polyline of the radius-0.2 semicircle: its apex on the mid line is a
    # chord's end point at x = lx - 0.2, so the disc meets it at (lx - 0.2 - R - 1.0) / SPEED
    assert seconds == pytest.approx((lx - c.bumper_radius - R - 1.0) / SPEED, abs=1e-12)
    arena.set_pose(1.2, ly, math.pi)
    _, kind = arena.start(*arena.motion(FORWARD))
    assert kind == BUMPERS[0] != BUMPERS[arena.lit]


def test_an_arc_meets_the_wall_where_its_circle_comes_within_the_radius():
    """A left turn (inner wheel at half speed): the centre runs on a circle of radius
    0.75 v / (0.5 v / b) = 1.5 b = 0.15 m; started heading east at (1.0, y0), its circle's
    centre is (1.0, y0 + 0.15) and its top is y0 + 0.3; with y0 = height - 0.12 - 0.3 + 0.01
    the disc reaches the north wall 1 cm before the top, where cos(angle turned) = ..."""
    c = cfg()
    arena = EventArena(c)
    y0 = c.height - R - 0.3 + 0.01
    arena.set_pose(1.0, y0, 0.0)
    speed, turn = arena.motion(LEFT)
    assert (speed, turn) == pytest.approx((0.75 * SPEED, 0.5 * SPEED / 0.1))
    seconds, kind = arena.start(speed, turn)
    # y(t) = yc - rho cos(w t): contact when y = height - R, so cos(w t) = (yc - (height - R)) / rho
    rho, yc = speed / turn, y0 + speed / turn
    expected = math.acos((yc - (c.height - R)) / rho) / turn
    assert kind == 2 and seconds == pytest.approx(expected, abs=1e-12)


def test_a_circle_that_stays_clear_never_touches_and_turning_on_the_spot_sweeps_nothing():
    arena = EventArena(cfg(turn="controlled"))
    arena.set_pose(1.1, 0.85, 0.3)
    assert arena.start(*arena.motion(LEFT))[0] == math.inf  # a 0.15 m circle in the open
    assert arena.start(*arena.motion(RIGHT, 1.0))[0] == math.inf  # u = 1: on the spot


def test_a_robot_touching_what_it_faces_touches_it_again_at_once_and_backs_away_freely():
    arena = EventArena(cfg())
    arena.set_pose(1.0, 0.6, math.pi / 2)
    seconds, _ = arena.start(*arena.motion(FORWARD))
    arena.stop(seconds)  # at the north wall
    assert arena.start(*arena.motion(FORWARD)) == (0.0, 2)
    back, _ = arena.start(-SPEED, 0.0)
    assert back > 1.0  # backing away: the next contact is the south wall's
    arena.stop(0.0)
    assert arena.bump_reflex() == pytest.approx(0.10 / SPEED, abs=1e-12)
    assert clearance(arena) == pytest.approx(0.10, abs=1e-12)


def test_a_reversal_blocked_behind_ends_at_the_contact():
    arena = EventArena(cfg())
    arena.set_pose(1.0, R + 0.04, math.pi / 2)  # 4 cm from the south wall, facing north
    assert arena.bump_reflex() == pytest.approx(0.04 / SPEED, abs=1e-12)
    assert clearance(arena) == pytest.approx(0.0, abs=1e-12)


def test_the_goal_reflex_switches_the_lights_reverses_and_turns_half_round():
    c = cfg()
    arena = EventArena(c)
    arena.set_pose(1.0, 0.85, 0.25)
    seconds = arena.goal_reflex()
    assert seconds == pytest.approx(0.10 / SPEED + math.pi * c.wheel_base / (2 * SPEED), abs=1e-12)
    x, y, heading = arena.pose
    assert (x, y) == pytest.approx((1.0 - 0.10 * math.cos(0.25), 0.85 - 0.10 * math.sin(0.25)), abs=1e-12)
    assert heading == pytest.approx(0.25 - math.pi, abs=1e-12) and arena.lit == 0


def test_the_event_world_fires_the_bump_on_the_first_microsecond_at_or_after_the_contact():
    """The kernel's view: a drive at the north wall from a known pose, in ticks of 1 us; a
    contact beyond the action's longest (5 s) is predicted again if the same motion goes on."""
    world = PhototaxisWorld(cfg(start_pose=(1.0, 1.2, 90.0)))
    assert world.tick_seconds == 1e-6 and world.step_ticks == 1
    world.reset()
    env = simpy.Environment()
    exact = (1.7 - 1.2 - R) / SPEED  # 3.1 s: within the action's 5 s
    event = world.act(env, FORWARD, math.ceil(exact * 1e6))
    assert event is not None
    env.run(event)
    assert event.value.cause is Cause.BUMP and event.value.duration == math.ceil(exact * 1e6) == env.now
    reflex = world.reflex(env, event.value)
    env.run(reflex)
    assert reflex.value == math.ceil(0.10 / SPEED * 1e6)
    # a stretch ending a tick before the contact: no event, and the pose is read at the stretch's end
    world2 = PhototaxisWorld(cfg(start_pose=(1.0, 1.2, 90.0)))
    world2.reset()
    env2 = simpy.Environment()
    ticks = math.ceil(exact * 1e6) - 1
    assert world2.act(env2, FORWARD, ticks) is None
    env2.run(until=ticks)
    world2.observe()
    assert world2.arena.pose[1] == pytest.approx(1.2 + SPEED * ticks * 1e-6, abs=1e-12)
    far = PhototaxisWorld(cfg(start_pose=(1.0, 0.3, 90.0)))  # 10.5 s from the north wall
    far.reset()
    env3 = simpy.Environment()
    five = 5_000_000
    assert far.act(env3, FORWARD, five) is None
    env3.run(until=five)
    exact = (1.7 - 0.3 - R) / SPEED
    event = far.act(env3, FORWARD, five)  # the same action decided again: the motion goes on
    assert event is None
    env3.run(until=2 * five)
    event = far.act(env3, FORWARD, five)
    assert event is not None
    env3.run(event)
    assert env3.now == pytest.approx(exact * 1e6, abs=1.0)  # within a tick of the exact contact


# ------------------------------------------------------------- closed form alone
@settings(max_examples=40, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(0.05, 0.5), st.sampled_from([-1.0, 1.0]), st.floats(0.05, 3.0))
def test_the_arc_contact_matches_a_fine_march_along_the_circle(heading, speed, sign, turn):
    """One segment, a circle: the closed form's first contact is where a march of 5,000
    points per turn first comes within the radius (to the march's resolution)."""
    seg = segment(0.0, 0.0, 1.0, 0.0, 7)
    m = Motion(0.5, 0.3, heading, speed, sign * turn)
    far = Enclosure(-1e3, -1e3, 1e3, 1e3, 2)  # walls out of reach
    seconds, kind = first_contact(m, 0.12, far, (Group(0.5, 0.0, 0.5, (seg,)),))
    period = math.tau / turn
    n = 5000
    marched = next((k * period / n for k in range(n + 1) if distance_to(seg, *m.at(k * period / n)[:2]) < 0.12), None)
    if marched is None:  # none, or a contact the march stepped over (a graze within one step)
        assert seconds == math.inf or distance_to(seg, *m.at(seconds)[:2]) == pytest.approx(0.12, abs=1e-9)
    else:
        assert kind == 7 and marched - period / n <= seconds <= marched + 1e-9
        assert distance_to(seg, *m.at(seconds)[:2]) == pytest.approx(0.12, abs=1e-9)


@settings(max_examples=60, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(0.05, 0.5), st.sampled_from([-1.0, 1.0]), st.floats(-9.0, -1.0),
       st.floats(-0.6, 0.6))
def test_a_slight_turn_meets_a_segment_where_it_touches_it_and_nowhere_before(heading, speed, sign, exponent, y):
    """A circle of 1 m to 5e8 m (a turn of 10^exponent rad/s) towards a segment 1.5 m
    ahead: at the predicted contact the disc touches it (to 1e-9 m), and a march of 4,000
    points up to there finds no overlap before."""
    seg = segment(2.0, y - 0.3, 2.0, y + 0.3, 7)
    turn = sign * 10.0 ** exponent
    m = Motion(0.5, 0.0, heading * 0.25, speed, turn)  # heading within 45 degrees of the segment
    walls = Enclosure(-1e3, -1e3, 1e3, 1e3, 2)  # out of reach
    seconds, kind = first_contact(m, 0.12, walls, (Group(2.0, y, 0.3, (seg,)),))
    if kind != 7:  # it passes the segment's end (to the far walls): the march finds no overlap either
        assert seconds > 40.0 and all(distance_to(seg, *m.at(k * 0.01)[:2]) > 0.12 - 1e-9 for k in range(4000))
        return
    assert distance_to(seg, *m.at(seconds)[:2]) == pytest.approx(0.12, abs=1e-9)
    assert all(distance_to(seg, *m.at(seconds * k / 4000)[:2]) > 0.12 - 1e-9 for k in range(4000))


# ------------------------------------------------------------ against the stepped arena
@st.composite
def drives(draw):
    """A free pose in a random arena (size, box), an action and a turn sharpness."""
    width = draw(st.floats(1.4, 3.0))
    height = draw(st.floats(1.0, 2.5))
    box = draw(st.booleans())
    centre = (draw(st.floats(0.35 * width, 0.65 * width)), draw(st.floats(0.35 * height, 0.65 * height)))
    try:
        c = cfg(width=width, height=height, box=box, box_centre=centre, box_size=(0.3, 0.3), ir=box,
                turn="controlled", start_pose=(0.5 * width, R + 0.01, 90.0) if not box else None)
    except ValueError:
        assume(False)
    x = draw(st.floats(R + 0.002, width - R - 0.002))
    y = draw(st.floats(R + 0.002, height - R - 0.002))
    heading = draw(st.floats(-math.pi, math.pi))
    action = draw(st.sampled_from([FORWARD, LEFT, RIGHT]))
    # slight turns too: their circles' radii (over 10^6 m below 1e-7) are where equations lose digits
    sharpness = draw(st.one_of(st.none(), st.floats(0.0, 0.95), st.floats(1e-11, 1e-4)))
    return c, (x, y, heading), action, sharpness


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(drives())
@example((cfg(width=2.0, height=2.0, turn="controlled", start_pose=(1.0, 0.13, 90.0)), (1.0, 1.0, 0.0),
          LEFT, 1e-9))  # a circle of 5e7 m, at the goal's bumper: once 1 s late, once a division by zero
def test_the_event_contact_is_within_one_physics_step_before_the_stepped_one(drive):
    agrees_with_the_stepped_arena(drive)


@pytest.mark.slow
@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(drives())
def test_the_event_contact_is_within_one_physics_step_before_the_stepped_one_many_drives(drive):
    agrees_with_the_stepped_arena(drive)


def agrees_with_the_stepped_arena(drive) -> None:
    c, (x, y, heading), action, sharpness = drive
    events, stepped = EventArena(c), SteppedArena(c.model_copy(update={"physics": "stepped"}))
    events.set_pose(x, y, heading)
    assume(not inside_box(c, events, x, y) and clearance(events) > 0.002)
    stepped.set_pose(x, y, heading)
    dt = c.physics_dt_ms / 1000.0
    steps, cause = stepped.drive(action, 30_000, sharpness)
    seconds, kind = events.start(*events.motion(action, sharpness))
    if cause is None:  # 300 s without a contact: a circle in the open
        assert seconds == math.inf
        return
    # the stepped path's chords lie off the exact arc by ~r (w dt)^2 / 24 (~1e-7 m): 1 us of slack
    assert steps * dt - dt - 1e-6 <= seconds <= steps * dt + 1e-6
    assert (Cause.GOAL if kind == BUMPERS[events.lit] else Cause.BUMP) is cause
    events.stop(seconds)
    gap = math.dist(events.pose[:2], stepped.pose[:2])
    assert gap <= c.speed * dt + 1e-6  # within one step's travel
    assert clearance(events) >= -1e-9  # the disc touches, never overlaps (collision_slop is 1 mm)
    assert clearance(events) <= 1e-9


def test_the_event_arena_never_overlaps_more_than_the_slop_through_a_whole_run():
    """A scripted run of 20 trials with the box: after every event the disc is clear of every segment."""
    from ncs_des.kernel.simulation import Observers, Plan, simulate
    from ncs_des.worlds.arena.scripted import ScriptedAgent

    world = PhototaxisWorld(cfg(box=True, ir=True))
    arena = world.arena
    at_contact, after = [], []

    def watched(reflex):
        def run():
            at_contact.append(clearance(arena))
            seconds = reflex()
            after.append(clearance(arena))
            return seconds
        return run

    arena.bump_reflex, arena.goal_reflex = watched(arena.bump_reflex), watched(arena.goal_reflex)
    ends = []
    simulate(world, ScriptedAgent(world.arena), Plan(trials=20, max_steps_per_trial=2**62),
             observers=Observers(trial_end=lambda learner, record: ends.append(record["reached"])))
    assert len(at_contact) > 20 and all(ends)  # the goal at every trial's end, and bumps
    # at every contact the disc touches a segment (to 1e-9 m) and overlaps none by more than a
    # millionth of pymunk's collision_slop; after every reflex it is clear
    assert max(abs(g) for g in at_contact) <= 1e-9 and min(at_contact) >= -COLLISION_SLOP * 1e-6
    assert min(after) >= -1e-9


@pytest.mark.parametrize("pose, expected", [
    ((1.1, 0.85), (1.1 + 0.2 + R, 0.85)),  # at the box's centre: out through the nearer side (x: 0.2 < 0.25)
    ((1.1, 0.55), (1.1, 0.85 - 0.25 - R)),  # over the south side: out south
    ((1.5, 0.85), (1.5, 0.85)),  # 0.2 m east of the box's east side: clear, left alone
])
def test_a_box_put_onto_the_robot_pushes_it_out_the_shortest_way(pose, expected):
    """The default box (0.4 x 0.5 m at the centre, 1.1, 0.85) appearing where the robot is."""
    arena = EventArena(cfg())
    arena.set_pose(*pose, 0.3)
    arena.set_box(True)
    assert arena.pose[:2] == pytest.approx(expected, abs=1e-12) and arena.pose[2] == pytest.approx(0.3)
    assert clearance(arena) >= -1e-12
    # beside a corner: pushed out along the line from the corner, to touch it
    arena.set_box(False)
    arena.set_pose(1.3 + 0.05, 0.6 - 0.05, 0.0)
    arena.set_box(True)
    x, y, _ = arena.pose
    assert math.hypot(x - 1.3, y - 0.6) == pytest.approx(R, abs=1e-12) and x - 1.3 == pytest.approx(0.6 - y)
