"""The stepped arena (``physics = "stepped"``): pymunk stepped at ``physics_dt_ms``.

The reference the event arena is tested against, and today's arithmetic bit
for bit.  The kernel's world calls :meth:`SteppedArena.drive` once per
stretch and the reflexes after a bump or a goal; simulated time is
``steps * physics_dt_ms`` milliseconds.  A contact is found after the step
in which the robot's disc first overlaps a shape (pymunk is not
continuous), so it comes up to one step late (docs/arena.md).
"""

from __future__ import annotations

import math
from typing import cast

from pymunk._chipmunk_cffi import lib as _cp  # the space's clock and cached contacts, as pymunk's pickling does
from pymunk.arbiter import _arbiter_from_dict, _arbiter_to_dict

from ...kernel.outcomes import Cause
from .config import ArenaConfig
from .physics import BUMPERS, Arena, count_ok, floats_ok


def _whole_steps(amount: float, rate: float, dt: float) -> int:
    """Steps needed to cover ``amount`` at ``rate`` per second (a hair of
    rounding tolerance, so an exact multiple is not rounded up)."""
    return max(0, math.ceil(amount / (rate * dt) - 1e-9))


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
    ok = ok and floats_ok(d["surface_vr"], 2) and floats_ok(d["n"], 2) and isinstance(d["contacts"], list)
    if not ok or d["count"] != len(d["contacts"]) or d["count"] > 2 or d["state"] > 4:
        raise ValueError("space.arbiters: expected the numbers of a cached contact")
    for c in d["contacts"]:
        if not (isinstance(c, dict) and set(c) == {"r1", "r2", "hash", *_CONTACT_FLOATS} and floats_ok(c["r1"], 2)
                and floats_ok(c["r2"], 2) and all(type(c[k]) is float for k in _CONTACT_FLOATS)
                and type(c["hash"]) is int and 0 <= c["hash"] < 2**64):  # fmt: skip
            raise ValueError("space.arbiters.contacts: expected the numbers of a contact point")
    return {**d, "a": shapes[d["a"]], "b": shapes[d["b"]]}


class SteppedArena(Arena):
    """The arena whose robot moves by pymunk steps of ``physics_dt_ms``.

    Public state besides :class:`~.physics.Arena`'s: ``steps`` (physics steps so far)."""

    def __init__(self, cfg: ArenaConfig):
        self.dt_ms = cfg.physics_dt_ms
        self.steps = 0
        self._dt = cfg.physics_dt_ms / 1000.0
        #: a resumed arena's contacts of its last physics step, as (normal x, normal y, shape type), until it steps:
        #: pymunk puts restored contacts back in its cache but not on the body, which is where _pressed looks
        self._resumed_contacts: list = []
        super().__init__(cfg)

    # ---------------------------------------------------------------- pose
    def _where(self) -> tuple[float, float, float]:
        x, y = self._body.position
        return x, y, self._body.angle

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
        self.load_changes(state)
        self.steps = count_ok(state["steps"], "steps")
        for key, n in (("position", 2), ("velocity", 2), ("angle", 0), ("angular_velocity", 0)):
            if not (floats_ok(state[key], n) if n else type(state[key]) is float and math.isfinite(state[key])):
                raise ValueError(f"{key}: expected {'two finite floats' if n else 'a finite float'}")
        self.set_pose(*cast("tuple[float, float]", state["position"]), state["angle"])
        self._body.velocity = tuple(state["velocity"])
        self._body.angular_velocity = state["angular_velocity"]
        space, raw = state["space"], self.space._space
        stamp, dt, ids = (count_ok(space["stamp"], "space.stamp", 32), space["dt"],
                          count_ok(space["shape_ids"], "space.shape_ids"))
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
        if not (isinstance(touching, list) and all(isinstance(t, list) and len(t) == 3 and floats_ok(t[:2], 2)
                                                   and type(t[2]) is int and t[2] in kinds
                                                   for t in touching)):  # fmt: skip
            raise ValueError("space.touching: expected [normal x, normal y, shape type] entries")
        self._resumed_contacts = [list(t) for t in touching]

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
