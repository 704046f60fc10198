"""Where things are in the arena, and whether a configuration of them makes sense.

The lights sit on the end walls (``LIGHT_MARGIN`` in from them, at mid
height), each inside a semicircular bumper of ``bumper_radius``; the robot is
a disc.  :func:`problems` lists what is wrong with an arena's geometry as a
whole (the keys' own ranges are checked by :class:`~.config.ArenaConfig`), and
:func:`box_problem` whether a box fits; both give ``(key, message)`` pairs so
that validation names the key.
"""

from __future__ import annotations

import math

#: how far in from its end wall each light is, metres (0: on the wall)
LIGHT_MARGIN = 0.0
#: the default start's gap between the robot and the unlit light's bumper, metres
START_CLEARANCE = 0.05
#: pymunk's ``Space.collision_bias`` (its default, which the arena keeps): the share of an
#: overlap left after one second of pymunk's correction, ``(1 - 0.1) ^ 60``
COLLISION_BIAS = (1.0 - 0.1) ** 60.0
#: the most physics steps one reflex (a bump's reversal, the goal's half turn) may take
MAX_REFLEX_STEPS = 1_000_000


def max_speed(robot_radius: float, physics_dt_ms: int) -> float:
    """The fastest ``speed`` (m/s) at which the robot cannot pass a wall, a bumper or
    the box (see :func:`step_problem`): ``robot_radius / 2 x (1 - COLLISION_BIAS^dt) / dt``."""
    dt = physics_dt_ms / 1000.0
    return robot_radius / 2 * (1.0 - COLLISION_BIAS**dt) / dt


def step_problem(cfg) -> tuple[str, str] | None:
    """Why the robot could pass through a wall, a bumper or the box, or a reflex
    would take too many steps (or None).

    Contacts are found after each step's move (pymunk is not continuous) and
    pushed apart along the normal from the nearest point of the other shape to
    the robot's centre.  Walls and bumpers are segments of no thickness, so a
    robot whose centre crosses one is pushed out on the far side, or not seen
    at all.  The robot's centre moves at most ``d = speed x dt`` in a step
    (forward runs at ``speed``; a turn's forward speed and a reversal's are
    lower; turning on the spot does not move it).  A drive stops after the
    step in which a contact begins, so one drive overlaps a wall by at most
    ``d``; but a robot already touching what it faces (its reversal blocked,
    or ``bump_reverse`` shorter than ``d``) steps into it once more at every
    action, and pymunk takes back only the share ``1 - COLLISION_BIAS^dt`` of
    an overlap per step.  Pushed so step after step, the overlap grows towards
    ``d / (1 - COLLISION_BIAS^dt)`` (measured: 21 mm with the defaults and no
    reversal, against 20 mm so derived).  Keeping that within half the radius
    keeps the centre on the near side of every segment and outside the box:
    ``speed <= robot_radius / 2 x (1 - COLLISION_BIAS^dt) / dt``, about
    ``3.16 x robot_radius`` per second whatever the step (0.368 m/s for the
    default 0.12 m radius at 10 ms; the default speed is 0.122 m/s).

    The event arena (``physics = "events"``) finds contacts exactly and steps
    nothing: no limit applies to it."""
    if getattr(cfg, "physics", "stepped") != "stepped":
        return None
    dt = cfg.physics_dt_ms / 1000.0
    step = cfg.speed * dt
    fastest = max_speed(cfg.robot_radius, cfg.physics_dt_ms)
    if cfg.speed > fastest:
        overlap = step / (1.0 - COLLISION_BIAS**dt)
        return ("speed",
                f"{cfg.speed} m/s moves the robot {step:.3g} m in a physics step of {cfg.physics_dt_ms} ms; pushed "
                         f"into a wall step after step it could overlap it by {overlap:.3g} m, "
                         "more than half its radius "
                         f"({cfg.robot_radius / 2:g} m), and pass through: need speed <= {fastest:.3g} m/s "
                         f"(robot_radius / 2 x (1 - 0.9^(60 dt)) / dt, docs/arena.md)")  # fmt: skip
    reverse = cfg.bump_reverse / step
    half_turn = math.pi * cfg.wheel_base / (2.0 * step)
    if max(reverse, half_turn) > MAX_REFLEX_STEPS:
        key = "bump_reverse" if reverse >= half_turn else "speed"
        return (key,
                f"a reflex would take {max(reverse, half_turn):,.0f} physics steps at {cfg.speed} m/s (a reversal of "
                     f"{cfg.bump_reverse} m, a half turn on a wheel base of {cfg.wheel_base} m), more "
                     f"than {MAX_REFLEX_STEPS:,}")  # fmt: skip
    return None


def light_positions(width: float, height: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """(west, east) light positions, metres."""
    return (LIGHT_MARGIN, height / 2), (width - LIGHT_MARGIN, height / 2)


def default_start(width: float, height: float, bumper_radius: float, robot_radius: float, lit: int):
    """On the mid line ``START_CLEARANCE`` in front of the unlit light's bumper,
    facing the lit light: ``(x, y, heading radians)``."""
    unlit = 1 - lit
    lx, ly = light_positions(width, height)[unlit]
    offset = bumper_radius + robot_radius + START_CLEARANCE
    return (lx + offset if unlit == 0 else lx - offset), ly, (0.0 if lit == 1 else math.pi)


def box_problem(width: float, height: float, centre, size) -> str | None:
    """Why a box of ``size`` centred at ``centre`` does not fit inside the walls (or None)."""
    (cx, cy), (sx, sy) = centre, size
    if sx <= 0 or sy <= 0:
        return f"the box's size must be positive, got [{sx}, {sy}]"
    if cx - sx / 2 <= 0 or cx + sx / 2 >= width or cy - sy / 2 <= 0 or cy + sy / 2 >= height:
        return f"a {sx} x {sy} m box centred at [{cx}, {cy}] does not lie inside the {width} x {height} m arena"
    return None


def _disc_meets_box(x: float, y: float, r: float, centre, size) -> bool:
    (cx, cy), (sx, sy) = centre, size
    dx = max(abs(x - cx) - sx / 2, 0.0)
    dy = max(abs(y - cy) - sy / 2, 0.0)
    return math.hypot(dx, dy) < r


def problems(cfg) -> list[tuple[str, str]]:
    """``(key, message)`` for each thing wrong with ``cfg``'s arena as a whole."""
    w, h, r, b = cfg.width, cfg.height, cfg.robot_radius, cfg.bumper_radius
    found = []
    if 2 * b >= h:
        found.append(("bumper_radius", f"a bumper of radius {b} m does not fit in the arena's height ({h} m)"))
    if 2 * r >= h or 2 * (b + LIGHT_MARGIN + r) >= w:
        found.append(("robot_radius",
                      f"a robot of radius {r} m does not fit between the walls and bumpers of a {w} x {h} m arena"))
    centre = cfg.box_centre if cfg.box_centre is not None else (w / 2, h / 2)
    box = box_problem(w, h, centre, cfg.box_size)
    if box is not None:
        found.append(("box_centre" if cfg.box_centre is not None else "box_size", box))
    if found:
        return found
    stepping = step_problem(cfg)
    if stepping is not None:
        return [stepping]
    if cfg.start_pose is None:
        x, y, _ = default_start(w, h, b, r, cfg.first_lit)
        if cfg.box and _disc_meets_box(x, y, r, centre, cfg.box_size):
            found.append(("box_size" if cfg.box_centre is None else "box_centre",
                          f"the robot's default start [{x:g}, {y:g}] overlaps the box; move "
                          "the box or give start_pose"))  # fmt: skip
        return found
    x, y, _ = cfg.start_pose
    if not (r <= x <= w - r and r <= y <= h - r):
        found.append(("start_pose", f"a robot of radius {r} m at [{x}, {y}] is not inside the {w} x {h} m arena"))
    elif any(math.hypot(x - lx, y - ly) < b + r for lx, ly in light_positions(w, h)):
        found.append(("start_pose", f"a robot at [{x}, {y}] overlaps a light's bumper"))
    elif cfg.box and _disc_meets_box(x, y, r, centre, cfg.box_size):
        found.append(("start_pose", f"a robot at [{x}, {y}] overlaps the box"))
    return found
