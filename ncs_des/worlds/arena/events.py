"""The event arena (``physics = "events"``, the default): motion in closed form, contacts predicted.

Between two events the wheel speeds are constant, so the robot's path is a
straight line or a circular arc (:class:`~.contacts.Motion`).  Nothing is
stepped: :meth:`EventArena.start` fixes the motion from the robot's pose and
predicts its first contact with the walls, the box and either bumper
(:func:`~.contacts.first_contact`, against the pymunk space's own segments);
:meth:`EventArena.move` puts the robot where the motion has taken it after
some seconds (a sensor sample reads the pose so), and the reflexes are timed
motions with their own contacts (a reversal blocked behind the robot ends
early).  Time here is in seconds; the world turns it into kernel ticks.
"""

from __future__ import annotations

import math

import pymunk

from .config import ArenaConfig
from .contacts import Enclosure, Group, Motion, Segment, first_contact, segment
from .physics import BUMPERS, WALL, Arena, floats_ok


class EventArena(Arena):
    """The arena whose robot moves in closed form between predicted events.

    Public state besides :class:`~.physics.Arena`'s: ``path`` (the current
    :class:`~.contacts.Motion`, None at rest)."""

    def __init__(self, cfg: ArenaConfig):
        self._x = self._y = self._heading = 0.0
        self.path: Motion | None = None
        self._groups: tuple[Group, ...] = ()
        #: the walls, as the contacts see them (the space's four wall segments)
        self.walls = Enclosure(0.0, 0.0, cfg.width, cfg.height, WALL)
        super().__init__(cfg)

    # ---------------------------------------------------------------- pose
    def _where(self) -> tuple[float, float, float]:
        return self._x, self._y, self._heading

    def set_pose(self, x: float, y: float, heading: float) -> None:
        """Teleport the robot, at rest."""
        self._x, self._y, self._heading = float(x), float(y), float(heading)
        self.path = None

    def set_box(self, present: bool, centre=None) -> None:
        """As the base's; a box put onto the robot (a change at a simulated
        time may) pushes it out, the shortest way, to touch the box's side."""
        super().set_box(present, centre)
        self._groups = self._obstacles()
        if present:
            self._push_out_of_box()

    def _push_out_of_box(self) -> None:
        (cx, cy), (sx, sy), r = self.box_centre, self.cfg.box_size, self.cfg.robot_radius
        dx, dy = self._x - cx, self._y - cy
        ox, oy = abs(dx) - sx / 2, abs(dy) - sy / 2  # the centre's distances outside the box's sides
        if ox > 0.0 and oy > 0.0:  # beside a corner: touching unless farther than r from it
            gap = math.hypot(ox, oy)
            if gap >= r:
                return
            scale = r / gap
            self._x = cx + math.copysign(sx / 2 + ox * scale, dx)
            self._y = cy + math.copysign(sy / 2 + oy * scale, dy)
        elif max(ox, oy) < r:  # over a side, or inside: out through the nearest side
            if ox >= oy:
                self._x = cx + math.copysign(sx / 2 + r, dx)
            else:
                self._y = cy + math.copysign(sy / 2 + r, dy)
        else:
            return
        self.path = None

    def _obstacles(self) -> tuple[Group, ...]:
        """The space's static shapes besides the walls (:attr:`walls`) as
        segment groups: each bumper and the box, skipped when out of reach."""
        box: list[Segment] = []
        bumpers: dict[int, list[Segment]] = {kind: [] for kind in BUMPERS}
        for shape in self.space.shapes:
            kind = shape.collision_type
            if shape.body.body_type != pymunk.Body.STATIC or kind == WALL:
                continue
            if isinstance(shape, pymunk.Segment):
                bumpers[kind].append(segment(shape.a.x, shape.a.y, shape.b.x, shape.b.y, kind))
            else:
                pts = [shape.body.local_to_world(v) for v in shape.get_vertices()]
                box.extend(segment(a.x, a.y, b.x, b.y, kind) for a, b in zip(pts, pts[1:] + pts[:1], strict=True))
        groups = []
        for k, kind in enumerate(BUMPERS):
            lx, ly = self.light_positions[k]
            groups.append(Group(lx, ly, self.cfg.bumper_radius, tuple(bumpers[kind])))
        if box:
            (cx, cy), (sx, sy) = self.box_centre, self.cfg.box_size
            groups.append(Group(cx, cy, 0.5 * math.hypot(sx, sy), tuple(box)))
        return tuple(groups)

    # ------------------------------------------------------------ its state
    def save_state(self) -> dict:
        """The arena between two trials, as data: the robot's pose (at rest),
        the lit light, the input permutation and every ``set_box`` so far."""
        return {"position": [self._x, self._y], "angle": self._heading, "lit": self.lit, "perm": list(self._perm),
                "box_log": [list(b) for b in self._box_log]}  # fmt: skip

    def load_state(self, state: dict) -> None:
        """Take back :meth:`save_state` into an arena built afresh from the same
        config (raises ``ValueError`` on anything else)."""
        self.load_changes(state)
        if not floats_ok(state["position"], 2):
            raise ValueError("position: expected two finite floats")
        angle = state["angle"]
        if type(angle) is not float or not math.isfinite(angle):
            raise ValueError("angle: expected a finite float")
        x, y = state["position"]
        self.set_pose(x, y, angle)

    # ------------------------------------------------------------- driving
    def start(self, speed: float, turn: float, horizon: float = math.inf) -> tuple[float, int]:
        """Start driving at forward ``speed`` and ``turn`` rate from the pose;
        return ``(seconds, collision type)`` of the first contact ahead
        (``(inf, 0)``: none within ``horizon`` seconds)."""
        self.path = Motion(self._x, self._y, self._heading, speed, turn)
        return first_contact(self.path, self.cfg.robot_radius, self.walls, self._groups, horizon)

    def obstacles(self) -> tuple[Enclosure, tuple[Group, ...]]:
        """The walls and the other segment groups the contacts are predicted against."""
        return self.walls, self._groups

    def move(self, seconds: float) -> None:
        """Put the robot where the current motion has taken it ``seconds``
        after it started (the motion holds: a later call measures from the
        same start)."""
        if self.path is not None:
            self._x, self._y, self._heading = self.path.at(seconds)

    def stop(self, seconds: float) -> None:
        """End the current motion ``seconds`` after it started: the robot stands there."""
        self.move(seconds)
        self.path = None

    def reverse(self) -> float:
        """Back straight up ``bump_reverse`` metres at ``speed`` (less if the
        robot's back meets something first); return the seconds it took."""
        speed, dist = self.cfg.speed, self.cfg.bump_reverse
        if dist == 0.0:
            return 0.0
        blocked, _ = self.start(-speed, 0.0, dist / speed)
        seconds = min(dist / speed, blocked)
        self.stop(seconds)
        return seconds

    def bump_reflex(self) -> float:
        """The bump sensors' reflex: stop and reverse :meth:`reverse`; the seconds it took."""
        return self.reverse()

    def goal_reflex(self) -> float:
        """At the lit bumper: the lights switch, the robot reverses as after a
        bump and rotates 180 degrees in place; the seconds it took."""
        self.set_lit(1 - self.lit)
        backed = self.reverse()
        rate = 2.0 * self.cfg.speed / self.cfg.wheel_base  # wheels at +-speed
        half_turn = math.pi / rate
        self.start(0.0, rate)
        self.stop(half_turn)
        return backed + half_turn
