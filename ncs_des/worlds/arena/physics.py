"""The robot arena of paper sections 7-9 (the LinuxBot experiment), on pymunk 7.

:class:`Arena` is what both physics share: the pymunk space (walls, the
lights' bumpers, the box, the robot's disc), the sensors, the actions'
wheel speeds and the changes.  How the robot moves is a subclass's:
:class:`~.events.EventArena` (``physics = "events"``) moves it in closed form
and predicts its contacts; :class:`~.stepped.SteppedArena` (``physics =
"stepped"``) steps pymunk at a fixed step.  No learning and no SimPy here.

The modelling choices, and why, are in docs/arena.md.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk

from .config import ArenaConfig
from .geometry import default_start, light_positions

FORWARD, LEFT, RIGHT = 0, 1, 2
#: the turn sharpness (``turn = "controlled"``) of the fixed turn: the inner wheel at half speed
FIXED_SHARPNESS = 0.25


def clip_sharpness(u) -> float:
    """A turn's sharpness as the arena drives it: ``u`` clipped to [0, 1]."""
    return min(max(float(u), 0.0), 1.0)
ACTION_NAMES = ("forward", "left", "right")

#: collision types
ROBOT, WALL, BOX, BUMPER0, BUMPER1 = 1, 2, 3, 4, 5
BUMPERS = (BUMPER0, BUMPER1)
#: the robot's own shape-filter category, masked out of the IR rays
ROBOT_CATEGORY = 0b1

BUMPER_SEGMENTS = 16
COLLISION_SLOP = 0.001
MAX_READING = 5.0


def floats_ok(value, n: int) -> bool:
    """Whether ``value`` is a list of ``n`` finite floats (a state read from a file)."""
    return isinstance(value, list) and len(value) == n and all(type(v) is float and math.isfinite(v) for v in value)


def count_ok(value, key: str, bits: int = 63) -> int:
    """``value`` if it is an ``int`` in ``[0, 2**bits)``, else ``ValueError`` naming ``key``."""
    if type(value) is not int or not 0 <= value < 2**bits:
        raise ValueError(f"{key}: expected an integer >= 0")
    return value


class Arena:
    """The arena's pymunk space, the robot and its sensors; a subclass moves it.

    Public state besides the interface methods: ``cfg``, ``space`` (the
    pymunk space, e.g. for drawing), ``light_positions`` (west, east),
    ``lit``, ``box_present`` and ``box_centre``."""

    n_actions = len(ACTION_NAMES)

    def __init__(self, cfg: ArenaConfig):
        self.cfg = cfg
        self.n_inputs = 6 if cfg.ir else 3
        self.lit: int = cfg.first_lit
        self._perm = list(range(self.n_inputs))
        self.light_positions = light_positions(cfg.width, cfg.height)
        half, turn = 0.75 * cfg.speed, 0.5 * cfg.speed / cfg.wheel_base
        #: (forward speed, turn rate) of each action
        self._motion = {FORWARD: (cfg.speed, 0.0), LEFT: (half, turn), RIGHT: (half, -turn)}
        self._light_dirs = tuple(math.radians(a) for a in cfg.light_sensor_angles)
        self._ir_dirs = tuple(math.radians(a) for a in cfg.ir_angles)
        self._ray_filter = pymunk.ShapeFilter(mask=pymunk.ShapeFilter.ALL_MASKS() ^ ROBOT_CATEGORY)
        self._hits: set[int] = set()  # the contacts begun in a step of the space (a stepped arena's)
        self.box_present = False
        self.box_centre = tuple(cfg.box_centre) if cfg.box_centre is not None else (cfg.width / 2, cfg.height / 2)
        self._box_shape: pymunk.Poly | None = None
        self._box_log: list = []  # every set_box, in order: a resumed arena replays them (the same shapes, added alike)
        self.space, self._body = self._build_space()
        self.set_box(cfg.box)
        self.set_pose(*self.start_pose())

    def __del__(self):
        """Detach every shape and body from the space before the collector
        frees them.  pymunk's objects are always in reference cycles, and the
        collector frees a cycle's C objects in any order: a body freed while
        its shapes are still in the space is then a use-after-free in
        Chipmunk (pymunk issue #209, a crash seen in the test suite).  The
        collector runs every finaliser before it frees anything, so this
        makes any order safe."""
        space = self.__dict__.get("space")
        if space is not None:
            try:  # noqa: SIM105 - not contextlib.suppress: a finaliser at exit may find contextlib torn down
                space.remove(*space.shapes, *space.bodies)
            except Exception:  # at interpreter exit pymunk may be half torn down; nothing to save then
                pass

    # ------------------------------------------------------------ building
    def _build_space(self):
        """Walls, bumpers, robot and contact handlers, always in the same order
        (pymunk is deterministic given the same insertion order and fixed dt)."""
        cfg = self.cfg
        space = pymunk.Space()
        space.collision_slop = COLLISION_SLOP
        w, h = cfg.width, cfg.height
        corners = ((0, 0), (w, 0), (w, h), (0, h))
        for a, b in zip(corners, corners[1:] + corners[:1], strict=True):
            self._add_static(space, pymunk.Segment(space.static_body, a, b, 0.0), WALL)
        for k, (lx, ly) in enumerate(self.light_positions):
            facing = 0.0 if k == 0 else math.pi  # the half of the circle inside the arena
            arc = [
                (lx + cfg.bumper_radius * math.cos(t), ly + cfg.bumper_radius * math.sin(t))
                for t in np.linspace(facing - math.pi / 2, facing + math.pi / 2, BUMPER_SEGMENTS + 1).tolist()
            ]
            for a, b in zip(arc, arc[1:], strict=False):
                self._add_static(space, pymunk.Segment(space.static_body, a, b, 0.0), BUMPERS[k])
        body = pymunk.Body(1.0, math.inf)
        disc = pymunk.Circle(body, cfg.robot_radius)
        disc.collision_type = ROBOT
        disc.friction = 0.0
        disc.filter = pymunk.ShapeFilter(categories=ROBOT_CATEGORY)
        space.add(body, disc)
        for other in (WALL, BOX, BUMPER0, BUMPER1):
            space.on_collision(ROBOT, other, begin=self._on_begin, data=other)
        return space, body

    @staticmethod
    def _add_static(space, shape, collision_type) -> None:
        shape.collision_type = collision_type
        shape.friction = 0.0
        space.add(shape)

    def _on_begin(self, arbiter, space, data) -> None:
        """A contact began this step: remember with what (``data`` is its type)."""
        self._hits.add(data)

    # ---------------------------------------------------------------- pose
    @property
    def pose(self) -> tuple[float, float, float]:
        """x, y in metres, heading in radians wrapped to [-pi, pi] (0 = +x, counter-clockwise)."""
        x, y, heading = self._where()
        return float(x), float(y), math.remainder(heading, math.tau)

    def _where(self) -> tuple[float, float, float]:
        """The robot's x, y and heading as the sensors read them (the heading not wrapped)."""
        raise NotImplementedError

    def set_pose(self, x: float, y: float, heading: float) -> None:
        """Teleport the robot, at rest (trial 0's start, tests)."""
        raise NotImplementedError

    def save_state(self) -> dict:
        """The arena between two trials, as data (the subclass's physics decides what)."""
        raise NotImplementedError

    def load_state(self, state: dict) -> None:
        """Take back :meth:`save_state` into an arena built afresh from the same config."""
        raise NotImplementedError

    def start_pose(self) -> tuple[float, float, float]:
        """``cfg.start_pose`` (degrees -> radians), or on the mid line
        ``START_CLEARANCE`` in front of the unlit light's bumper, facing the lit light."""
        if self.cfg.start_pose is not None:
            x, y, degrees = self.cfg.start_pose
            return float(x), float(y), math.radians(degrees)
        cfg = self.cfg
        return default_start(cfg.width, cfg.height, cfg.bumper_radius, cfg.robot_radius, self.lit)

    # ------------------------------------------------------------- changes
    def set_lit(self, light: int) -> None:
        """Switch on light 0 (west) or 1 (east); the other goes off."""
        if light not in (0, 1):
            raise ValueError(f"light must be 0 (west) or 1 (east), got {light!r}")
        self.lit = light

    def set_box(self, present: bool, centre=None) -> None:
        """Put the box in, take it out, or move it (``centre`` None: where it was)."""
        self._box_log.append([bool(present), None if centre is None else [float(centre[0]), float(centre[1])]])
        if centre is not None:
            self.box_centre = (float(centre[0]), float(centre[1]))
        if self._box_shape is not None:
            self.space.remove(self._box_shape)
            self._box_shape = None
        self.box_present = bool(present)
        if present:
            (cx, cy), (sx, sy) = self.box_centre, self.cfg.box_size
            x0, x1, y0, y1 = cx - sx / 2, cx + sx / 2, cy - sy / 2, cy + sy / 2
            self._box_shape = pymunk.Poly(self.space.static_body, [(x0, y0), (x1, y0), (x1, y1), (x0, y1)])
            self._add_static(self.space, self._box_shape, BOX)

    def swap_inputs(self, i: int, j: int) -> None:
        """Swap what inputs ``i`` and ``j`` of ``sense()`` carry (section 9.4)."""
        self._perm[i], self._perm[j] = self._perm[j], self._perm[i]

    def load_changes(self, state: dict) -> None:
        """Take back the changes of a saved state (``box_log``, ``perm``,
        ``lit``) into an arena built afresh from the same config (raises
        ``ValueError`` on anything else)."""
        box_log, perm = state["box_log"], state["perm"]
        if not (isinstance(box_log, list) and box_log and box_log[0] == self._box_log[0] and len(self._box_log) == 1):
            raise ValueError("box_log: expected the set_box calls since this config's own")
        if not (isinstance(perm, list) and sorted(perm) == list(range(self.n_inputs))
                and all(type(k) is int for k in perm)):
            raise ValueError(f"perm: expected a permutation of 0..{self.n_inputs - 1}")
        if state["lit"] not in (0, 1) or type(state["lit"]) is not int:
            raise ValueError("lit: expected 0 or 1")
        for present, centre in box_log[1:]:
            if not isinstance(present, bool) or not (centre is None or floats_ok(centre, 2)):
                raise ValueError("box_log: expected [present, null or [x, y]] entries")
            self.set_box(present, centre)
        self.lit, self._perm = state["lit"], list(perm)

    # ------------------------------------------------------------- sensors
    # The _lights/_ir_* helpers work on plain floats: a sense() call builds one
    # array at the end instead of several small numpy temporaries.
    def _lights(self) -> list[float]:
        x, y, angle = self._where()
        lx, ly = self.light_positions[self.lit]
        fall = 1.0 - math.hypot(lx - x, ly - y) / self.cfg.light_range
        if fall <= 0.0:
            return [0.0, 0.0, 0.0]
        bearing = math.atan2(ly - y, lx - x) - angle
        scale = MAX_READING * fall
        return [scale * max(0.0, math.cos(bearing - d)) for d in self._light_dirs]

    def _ir_distances(self) -> list[float]:
        x, y, heading = self._where()
        r = self.cfg.robot_radius
        reach = r + self.cfg.ir_range[1]
        out = []
        for offset in self._ir_dirs:
            end = (x + reach * math.cos(heading + offset), y + reach * math.sin(heading + offset))
            hit = self.space.segment_query_first((x, y), end, 0.0, self._ray_filter)
            out.append(math.inf if hit is None else max(0.0, hit.alpha * reach - r))
        return out

    def _ir_readings(self) -> list[float]:
        near, far = self.cfg.ir_range
        if self.cfg.ir_response == "log":
            span = math.log(far / near)
            return [MAX_READING * min(1.0, max(0.0, math.log(far / max(d, near)) / span)) for d in self._ir_distances()]
        return [MAX_READING * min(1.0, max(0.0, (far - d) / (far - near))) for d in self._ir_distances()]

    def light_readings(self) -> np.ndarray:
        """Raw L, C, R light readings in [0, 5] (cosine law times linear fall-off)."""
        return np.array(self._lights())

    def ir_distances(self) -> np.ndarray:
        """Metres from the robot's edge to the first shape along each IR ray
        (L, C, R), 0 when overlapping, inf if none within ``ir_range[1]``."""
        return np.array(self._ir_distances())

    def ir_readings(self) -> np.ndarray:
        """Raw L, C, R IR readings in [0, 5]: 5 at or below the near range, 0 at
        or beyond the far range (nothing seen); in between linear in the
        distance, or with ``ir_response = "log"`` linear in its logarithm."""
        return np.array(self._ir_readings())

    def sense(self) -> np.ndarray:
        """The learner's input: light L, C, R (+ IR L, C, R with ``cfg.ir``), permuted."""
        raw = self._lights() + self._ir_readings() if self.cfg.ir else self._lights()
        return np.array([raw[k] for k in self._perm])

    def motion(self, action: int, sharpness: float | None = None) -> tuple[float, float]:
        """``(forward speed, turn rate)`` of ``action``.  ``sharpness`` u in
        [0, 1] (``turn = "controlled"``) sets a turn's rate: the outer wheel
        runs at ``speed``, the inner one at ``speed x (1 - 2u)``, so u = 0.25
        is the fixed turn (the inner wheel at half speed) and 1 turns on the
        spot.  Forward ignores it."""
        if sharpness is None or action == FORWARD:
            return self._motion[action]
        s, u = self.cfg.speed, clip_sharpness(sharpness)
        turn = 2.0 * s * u / self.cfg.wheel_base
        return s * (1.0 - u), turn if action == LEFT else -turn
