"""The robot arena of paper sections 7-9 (the LinuxBot experiment), on pymunk 7.

Physics and sensors only: no learning and no SimPy here.  The kernel calls
:meth:`Arena.drive` once per sample period and the reflexes after a bump or a
goal; simulated time is ``Arena.steps * Arena.dt_ms`` milliseconds.

The modelling choices, and why, are in docs/arena.md.
"""

from __future__ import annotations

import math
from typing import cast

import numpy as np
import pymunk
from pymunk._chipmunk_cffi import lib as _cp  # the space's clock and cached contacts, as pymunk's pickling does
from pymunk.arbiter import _arbiter_from_dict, _arbiter_to_dict

from ...kernel.outcomes import Cause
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


def _whole_steps(amount: float, rate: float, dt: float) -> int:
    """Steps needed to cover ``amount`` at ``rate`` per second (a hair of
    rounding tolerance, so an exact multiple is not rounded up)."""
    return max(0, math.ceil(amount / (rate * dt) - 1e-9))


def _floats(value, n: int) -> bool:
    return isinstance(value, list) and len(value) == n and all(type(v) is float and math.isfinite(v) for v in value)


def _count(value, key: str, bits: int = 63) -> int:
    if type(value) is not int or not 0 <= value < 2**bits:
        raise ValueError(f"{key}: expected an integer >= 0")
    return value


#: a saved arbiter's numbers ("a", "b": shape indices) and a contact's
_ARBITER_FLOATS, _ARBITER_INTS = ("e", "u"), ("count", "swapped", "stamp", "state")
_CONTACT_FLOATS = ("nMass", "tMass", "bounce", "jnAcc", "jtAcc", "jBias", "bias")


def _arbiter_fields(d, shapes) -> dict:
    """A saved arbiter checked field by field, with its shapes as pymunk objects
    (``ValueError`` on anything else: pymunk would take it unchecked)."""
    if not isinstance(d, dict) or set(d) != {"a", "b", "surface_vr", "n", "contacts", *_ARBITER_FLOATS, *_ARBITER_INTS}:
        raise ValueError("space.arbiters: expected the fields of a cached contact")
    for k in ("a", "b"):
        if type(d[k]) is not int or not 0 <= d[k] < len(shapes):
            raise ValueError(f"space.arbiters.{k}: expected a shape index below {len(shapes)}")
    ok = (all(type(d[k]) is float for k in _ARBITER_FLOATS)
          and all(type(d[k]) is int and 0 <= d[k] < 2**32 for k in _ARBITER_INTS))
    ok = ok and _floats(d["surface_vr"], 2) and _floats(d["n"], 2) and isinstance(d["contacts"], list)
    if not ok or d["count"] != len(d["contacts"]) or d["count"] > 2 or d["state"] > 4:
        raise ValueError("space.arbiters: expected the numbers of a cached contact")
    for c in d["contacts"]:
        if not (isinstance(c, dict) and set(c) == {"r1", "r2", "hash", *_CONTACT_FLOATS} and _floats(c["r1"], 2)
                and _floats(c["r2"], 2) and all(type(c[k]) is float for k in _CONTACT_FLOATS)
                and type(c["hash"]) is int and 0 <= c["hash"] < 2**64):  # fmt: skip
            raise ValueError("space.arbiters.contacts: expected the numbers of a contact point")
    return {**d, "a": shapes[d["a"]], "b": shapes[d["b"]]}


class Arena:
    """The arena's pymunk space, the robot, its sensors and its reflexes.

    Public state besides the interface methods: ``cfg``, ``space`` (the
    pymunk space, e.g. for drawing), ``light_positions`` (west, east),
    ``box_present`` and ``box_centre``."""

    n_actions = len(ACTION_NAMES)

    def __init__(self, cfg: ArenaConfig):
        self.cfg = cfg
        self.n_inputs = 6 if cfg.ir else 3
        self.dt_ms = cfg.physics_dt_ms
        self.steps = 0
        self.lit: int = cfg.first_lit
        self._dt = cfg.physics_dt_ms / 1000.0
        self._perm = list(range(self.n_inputs))
        self.light_positions = light_positions(cfg.width, cfg.height)
        half, turn = 0.75 * cfg.speed, 0.5 * cfg.speed / cfg.wheel_base
        #: (forward speed, turn rate) of each action
        self._motion = {FORWARD: (cfg.speed, 0.0), LEFT: (half, turn), RIGHT: (half, -turn)}
        self._light_dirs = tuple(math.radians(a) for a in cfg.light_sensor_angles)
        self._ir_dirs = tuple(math.radians(a) for a in cfg.ir_angles)
        self._ray_filter = pymunk.ShapeFilter(mask=pymunk.ShapeFilter.ALL_MASKS() ^ ROBOT_CATEGORY)
        self._hits: set[int] = set()
        #: a resumed arena's contacts of its last physics step, as (normal x, normal y, shape type), until it steps:
        #: pymunk puts restored contacts back in its cache but not on the body, which is where _pressed looks
        self._resumed_contacts: list = []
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
        x, y = self._body.position
        return float(x), float(y), math.remainder(self._body.angle, math.tau)

    def set_pose(self, x: float, y: float, heading: float) -> None:
        """Teleport the robot, at rest (trial 0's start, tests); contacts
        recorded so far are forgotten."""
        body = self._body
        body.position = (x, y)
        body.angle = heading
        body.velocity = (0.0, 0.0)
        body.angular_velocity = 0.0
        self.space.reindex_shapes_for_body(body)
        self._hits.clear()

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

    # ------------------------------------------------------------ its state
    def save_state(self) -> dict:
        """The arena between two trials, as data: the robot's pose and
        velocities, the lit light, the input permutation, every ``set_box`` so
        far, the physics steps, and of the pymunk space what a step reads from
        its past: its timestamp, the last step's dt (it scales the cached
        impulses) and its cached contacts (arbiters, with shapes by their
        index in ``space.shapes``)."""
        body, shapes = self._body, {shape: k for k, shape in enumerate(self.space.shapes)}
        touching = []  # what _pressed reads: the contacts of the last step, on the robot's body
        self._body.each_arbiter(lambda a: touching.append([a.normal.x, a.normal.y, a.shapes[1].collision_type]))
        arbiters = []
        for arb in self.space._get_arbiters():
            d = _arbiter_to_dict(arb, self.space)
            d["a"], d["b"] = shapes[d["a"]], shapes[d["b"]]
            arbiters.append(d)
        return {
            "position": list(body.position), "angle": body.angle,
            "velocity": list(body.velocity), "angular_velocity": body.angular_velocity,
            "lit": self.lit, "perm": list(self._perm), "box_log": [list(b) for b in self._box_log], "steps": self.steps,
            "space": {"stamp": int(_cp.cpSpaceGetTimestamp(self.space._space)),
                      "dt": float(_cp.cpSpaceGetCurrentTimeStep(self.space._space)),
                      "shape_ids": int(_cp.cpSpaceGetShapeIDCounter(self.space._space)),
                      "arbiters": arbiters, "touching": touching + self._resumed_contacts},
        }  # fmt: skip

    def load_state(self, state: dict) -> None:
        """Take back :meth:`save_state` into an arena built afresh from the same
        config (raises ``ValueError`` on anything else)."""
        box_log, perm = state["box_log"], state["perm"]
        if not (isinstance(box_log, list) and box_log and box_log[0] == self._box_log[0] and len(self._box_log) == 1):
            raise ValueError("box_log: expected the set_box calls since this config's own")
        if not (isinstance(perm, list) and sorted(perm) == list(range(self.n_inputs))
                and all(type(k) is int for k in perm)):
            raise ValueError(f"perm: expected a permutation of 0..{self.n_inputs - 1}")
        if state["lit"] not in (0, 1) or type(state["lit"]) is not int:
            raise ValueError("lit: expected 0 or 1")
        for present, centre in box_log[1:]:
            if not isinstance(present, bool) or not (centre is None or _floats(centre, 2)):
                raise ValueError("box_log: expected [present, null or [x, y]] entries")
            self.set_box(present, centre)
        self.lit, self._perm = state["lit"], list(perm)
        self.steps = _count(state["steps"], "steps")
        for key, n in (("position", 2), ("velocity", 2), ("angle", 0), ("angular_velocity", 0)):
            if not (_floats(state[key], n) if n else type(state[key]) is float and math.isfinite(state[key])):
                raise ValueError(f"{key}: expected {'two finite floats' if n else 'a finite float'}")
        self.set_pose(*cast("tuple[float, float]", state["position"]), state["angle"])
        self._body.velocity = tuple(state["velocity"])
        self._body.angular_velocity = state["angular_velocity"]
        space, raw = state["space"], self.space._space
        stamp, dt, ids = (_count(space["stamp"], "space.stamp", 32), space["dt"],
                          _count(space["shape_ids"], "space.shape_ids"))
        if type(dt) is not float or not math.isfinite(dt) or dt < 0:
            raise ValueError("space.dt: expected a finite float >= 0")
        _cp.cpSpaceSetTimestamp(raw, stamp)
        _cp.cpSpaceSetCurrentTimeStep(raw, dt)
        _cp.cpSpaceSetShapeIDCounter(raw, ids)
        shapes = list(self.space.shapes)
        for d in space["arbiters"]:
            _cp.cpSpaceAddCachedArbiter(raw, _arbiter_from_dict(_arbiter_fields(d, shapes), self.space))
        touching = space["touching"]
        kinds = {shape.collision_type for shape in shapes}
        if not (isinstance(touching, list) and all(isinstance(t, list) and len(t) == 3 and _floats(t[:2], 2)
                                                   and type(t[2]) is int and t[2] in kinds
                                                   for t in touching)):  # fmt: skip
            raise ValueError("space.touching: expected [normal x, normal y, shape type] entries")
        self._resumed_contacts = [list(t) for t in touching]

    # ------------------------------------------------------------- sensors
    # The _lights/_ir_* helpers work on plain floats: a sense() call builds one
    # array at the end instead of several small numpy temporaries.
    def _lights(self) -> list[float]:
        x, y = self._body.position
        lx, ly = self.light_positions[self.lit]
        fall = 1.0 - math.hypot(lx - x, ly - y) / self.cfg.light_range
        if fall <= 0.0:
            return [0.0, 0.0, 0.0]
        bearing = math.atan2(ly - y, lx - x) - self._body.angle
        scale = MAX_READING * fall
        return [scale * max(0.0, math.cos(bearing - d)) for d in self._light_dirs]

    def _ir_distances(self) -> list[float]:
        x, y = self._body.position
        heading = self._body.angle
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

    # ------------------------------------------------------------- driving
    def _run(self, speed: float, turn: float, n: int, stop_on_contact: bool) -> int:
        """Step up to ``n`` times at forward ``speed`` and ``turn`` rate; return
        the steps taken.  Contacts begun on the way are left in ``self._hits``."""
        body, step, dt = self._body, self.space.step, self._dt
        hits = self._hits
        hits.clear()
        if n:
            self._resumed_contacts = []
        body.angular_velocity = turn
        half_turn = 0.5 * turn * dt
        cos, sin = math.cos, math.sin
        taken = n
        for i in range(n):
            a = body.angle + half_turn
            body.velocity = (speed * cos(a), speed * sin(a))
            step(dt)
            if stop_on_contact and hits:
                taken = i + 1
                break
        body.velocity = (0.0, 0.0)
        body.angular_velocity = 0.0
        self.steps += taken
        return taken

    def _pressed(self) -> set[int]:
        """Types of the shapes the robot already touches and faces into: a drive
        starting so would push into them without a contact beginning."""
        a = self._body.angle
        hx, hy = math.cos(a), math.sin(a)
        pressed = set()

        def check(arbiter):
            n = arbiter.normal  # from the robot (shape a) towards the other shape
            if n.x * hx + n.y * hy > 0.0:
                pressed.add(arbiter.shapes[1].collision_type)

        self._body.each_arbiter(check)
        for nx, ny, kind in self._resumed_contacts:
            if nx * hx + ny * hy > 0.0:
                pressed.add(kind)
        return pressed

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

    def drive(self, action: int, max_steps: int, sharpness: float | None = None) -> tuple[int, Cause | None]:
        """Run the wheels for ``action`` (at turn ``sharpness``, see
        :meth:`motion`) for up to ``max_steps`` physics steps.

        Stops after the step in which the robot's body first touched something:
        returns ``(steps_taken, Cause.GOAL)`` if that included the lit light's
        bumper, ``(steps_taken, Cause.BUMP)`` for anything else (wall, box, the
        unlit bumper), else ``(max_steps, None)``.  A robot that already
        touches something it faces (left so by a reflex) touches it again in
        its first step."""
        speed, turn = self.motion(action, sharpness)
        pressed = self._pressed()
        taken = self._run(speed, turn, min(1, max_steps) if pressed else max_steps, stop_on_contact=True)
        touched = self._hits | pressed
        if not touched:
            return taken, None
        return taken, (Cause.GOAL if BUMPERS[self.lit] in touched else Cause.BUMP)

    def _reverse(self) -> int:
        """Back straight up ``bump_reverse`` metres at ``speed``, stopping early
        if the robot's back touches something."""
        dist = self.cfg.bump_reverse
        n = _whole_steps(dist, self.cfg.speed, self._dt)
        return self._run(-dist / (n * self._dt), 0.0, n, stop_on_contact=True) if n else 0

    def bump_reflex(self) -> int:
        """The bump sensors' reflex: stop, reverse ``bump_reverse`` metres
        straight back (heading unchanged; less if the robot's back meets
        something); return the physics steps used."""
        return self._reverse()

    def goal_reflex(self) -> int:
        """At the lit bumper: the lights switch, the robot reverses as after a
        bump and rotates 180 degrees in place; return the physics steps used."""
        self.set_lit(1 - self.lit)
        used = self._reverse()
        rate = 2.0 * self.cfg.speed / self.cfg.wheel_base  # wheels at +-speed
        n = _whole_steps(math.pi, rate, self._dt)
        return used + self._run(0.0, math.pi / (n * self._dt), n, stop_on_contact=False)
