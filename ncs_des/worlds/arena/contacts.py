"""When a moving disc first touches a static segment: contact prediction in closed form.

Between two events the robot's wheel speeds are constant, so its centre moves
on a straight line (no turn) or on a circle (a turn): :class:`Motion`.  The
obstacles (walls, the box's sides, the bumpers' chords) are segments of no
thickness, so the disc of radius ``r`` touches one when its centre comes
within ``r`` of it, i.e. when the centre enters the segment's *capsule*: the
rectangle of half-width ``r`` along it and a disc of radius ``r`` at each
end.  :func:`first_contact` solves that entry exactly:

* the rectangle's long sides: the centre's signed distance from the
  segment's line is linear in time on a straight path (one division) and a
  sine on a circle (an arcsine), checked to fall within the segment's length;
* the end discs: a quadratic on a straight path, again a sine on a circle.

Only entries count (the distance falling through ``r``), so a robot that
touches something and moves away from it is free; one that touches it and
moves into it touches it again at once (time 0).  A circle is periodic, so
its first contact, if any, is within one turn.  On a wide circle (the
slow turns of a small sharpness, radius over :data:`FAR`) these equations
about the far-off centre lose digits, so there they are solved in the
robot's own frame: each is a quadratic in tan(theta / 2), theta the angle
turned (:func:`_turned`).  Broad phase: a group of
segments (a bumper, the box) is skipped when the path never comes within
``r`` of the group's bounding circle.  The design and its accuracy are in
docs/arena.md.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

#: a robot this close to a segment (metres beyond its radius) touches it
TOUCH = 1e-9
#: on a circle wider than this (metres) a contact is solved in the robot's frame (:func:`_turned`):
#: the circle's centre is then far away, and equations about it lose digits as the radius grows
#: (an end point's: the robot's radius is lost beside the circle's once it passes about 10^6 m)
FAR = 1.0
#: a turn slower than this (rad/s) is driven straight: its circle's radius (over 10^8 m at the
#: default speed) is beyond what the closed form resolves, and over an hour's action the heading
#: would drift less than 4e-6 rad
STRAIGHT = 1e-9
INF = math.inf
TAU = math.tau


class Motion(NamedTuple):
    """A robot's motion from pose ``(x, y, heading)``: forward ``speed`` (m/s,
    negative backwards) and ``turn`` rate (rad/s, counter-clockwise)."""

    x: float
    y: float
    heading: float
    speed: float
    turn: float

    def at(self, t: float) -> tuple[float, float, float]:
        """The pose ``t`` seconds into the motion, in closed form (on a circle:
        the chord of length ``2 v / w sin(w t / 2)`` at heading ``a + w t / 2``)."""
        x, y, a, v, w = self
        if abs(w) < STRAIGHT:
            return x + v * t * math.cos(a), y + v * t * math.sin(a), a
        half = 0.5 * w * t
        chord = 2.0 * v / w * math.sin(half)
        return x + chord * math.cos(a + half), y + chord * math.sin(a + half), a + 2.0 * half


class Segment(NamedTuple):
    """An obstacle segment from ``(ax, ay)``, along the unit vector ``(ux, uy)``
    for ``length`` metres; ``kind``: its collision type.  Made by :func:`segment`."""

    ax: float
    ay: float
    bx: float
    by: float
    ux: float
    uy: float
    length: float
    kind: int


def segment(ax: float, ay: float, bx: float, by: float, kind: int) -> Segment:
    """The segment from ``(ax, ay)`` to ``(bx, by)``, its direction worked out once."""
    length = math.hypot(bx - ax, by - ay)
    return Segment(ax, ay, bx, by, (bx - ax) / length, (by - ay) / length, length, kind)


class Enclosure(NamedTuple):
    """The walls of the rectangle ``[x0, x1] x [y0, y1]``, met from inside.

    Inside it, the nearest wall's distance is the least of the four
    distances to the walls' lines (the walls meet at the corners), so the
    disc first touches a wall when its centre leaves the rectangle shrunk
    by its radius: one division per axis on a line, one arcsine per wall on
    a circle."""

    x0: float
    y0: float
    x1: float
    y1: float
    kind: int


class Group(NamedTuple):
    """Segments inside the circle of ``radius`` round ``(cx, cy)``."""

    cx: float
    cy: float
    radius: float
    segments: tuple[Segment, ...]


def first_contact(m: Motion, r: float, walls: Enclosure, groups: Sequence[Group],
                  horizon: float = INF) -> tuple[float, int]:
    """``(seconds, kind)`` of the first contact of a disc of radius ``r``
    moving as ``m`` from inside ``walls`` with them or a segment of
    ``groups``; ``(inf, 0)`` if it touches none within ``horizon`` seconds
    (a contact later than that may be reported as none)."""
    if m.speed == 0.0:
        return INF, 0  # a disc turning on the spot sweeps nothing
    straight = abs(m.turn) < STRAIGHT
    if straight:
        best = _line_exit(m, r, walls)
        reach = abs(m.speed) * min(best, horizon)  # the path that matters: up to the wall, or the horizon
        c, d = math.cos(m.heading), math.sin(m.heading)
        if m.speed < 0.0:
            c, d = -c, -d
    else:
        best = _arc_exit(m, r, walls)
        rho = m.speed / m.turn
        far = abs(rho) > FAR
        cx, cy = m.x - rho * math.sin(m.heading), m.y + rho * math.cos(m.heading)
    kind = walls.kind if best != INF else 0
    for g in groups:
        near = r + g.radius + TOUCH
        ex, ey = g.cx - m.x, g.cy - m.y
        if straight:  # the group's circle within reach of the path, from the pose for `reach` metres
            along = min(max(ex * c + ey * d, 0.0), reach)
            if (ex - along * c) ** 2 + (ey - along * d) ** 2 > near * near:
                continue
            for s in g.segments:
                t = _line_contact(m, r, s)
                if t < best:
                    best, kind = t, s.kind
        else:  # the group's circle within reach of the path's circle
            if abs(math.hypot(g.cx - cx, g.cy - cy) - abs(rho)) > near:
                continue
            for s in g.segments:
                t = _far_arc_contact(m, r, s) if far else _arc_contact(m, r, s, cx, cy, rho)
                if t < best:
                    best, kind = t, s.kind
    return (best, kind) if best <= horizon else (INF, 0)


def _line_exit(m: Motion, r: float, walls: Enclosure) -> float:
    """When the centre, moving straight, leaves the rectangle shrunk by ``r`` (0: moving out of it now)."""
    vx, vy = m.speed * math.cos(m.heading), m.speed * math.sin(m.heading)
    best = INF
    for p, v, low, high in ((m.x, vx, walls.x0 + r, walls.x1 - r), (m.y, vy, walls.y0 + r, walls.y1 - r)):
        if v > 0.0:
            t = (high - p) / v
        elif v < 0.0:
            t = (low - p) / v
        else:
            continue
        if t < best:
            best = t
    return max(best, 0.0)


def _arc_exit(m: Motion, r: float, walls: Enclosure) -> float:
    """When the centre, moving on a circle, leaves the rectangle shrunk by ``r`` (inf: it stays inside)."""
    x0, y0, a0, v, w = m
    if _line_exit(Motion(x0, y0, a0, v, 0.0), r, walls) <= TOUCH / abs(v):
        return 0.0  # at a wall and moving out through it
    rho = v / w
    if abs(rho) > FAR:
        return _far_arc_exit(m, r, walls)
    cx, cy = x0 - rho * math.sin(a0), y0 + rho * math.cos(a0)
    best = INF
    # x = cx + rho sin(phi), its rate v cos(phi); y = cy - rho cos(phi), its rate v sin(phi)
    for line, outward in ((walls.x1 - r, 1.0), (walls.x0 + r, -1.0)):
        q = (line - cx) / rho
        if -1.0 <= q <= 1.0:
            base = math.asin(q)
            for phi in (base, math.pi - base):
                if outward * v * math.cos(phi) > 0.0:
                    t = _delay(phi, a0, w)
                    if t < best:
                        best = t
    for line, outward in ((walls.y1 - r, 1.0), (walls.y0 + r, -1.0)):
        q = (cy - line) / rho  # cos(phi)
        if -1.0 <= q <= 1.0:
            base = math.acos(q)
            for phi in (base, -base):
                if outward * v * math.sin(phi) > 0.0:
                    t = _delay(phi, a0, w)
                    if t < best:
                        best = t
    return best


def _far_arc_exit(m: Motion, r: float, walls: Enclosure) -> float:
    """:func:`_arc_exit` on a wide circle, solved in the robot's frame."""
    x0, y0, a0, v, w = m
    rho, c, d = v / w, math.cos(a0), math.sin(a0)
    best = INF
    # x = x0 + rho (cos a0 sin(theta) - sin a0 (1 - cos(theta)))
    # y = y0 + rho (sin a0 sin(theta) + cos a0 (1 - cos(theta)))
    for p, along, across, lines, rate in ((x0, c, -d, (walls.x1 - r, walls.x0 + r), math.cos),
                                         (y0, d, c, (walls.y1 - r, walls.y0 + r), math.sin)):
        for line, outward in zip(lines, (1.0, -1.0), strict=True):
            for t in _turned(w, p - line, rho * along, rho * across):
                if t < best and outward * v * rate(a0 + w * t) > 0.0:
                    best = t
    return best


def _line_contact(m: Motion, r: float, s: Segment) -> float:
    """First entry of the centre, moving straight, into the segment's capsule (inf: none)."""
    vx, vy = m.speed * math.cos(m.heading), m.speed * math.sin(m.heading)
    ux, uy, length = s.ux, s.uy, s.length
    px, py = m.x - s.ax, m.y - s.ay
    # the long sides: the signed distance from the segment's line is s0 + t sv
    s0, sv = py * ux - px * uy, vy * ux - vx * uy
    if abs(s0) <= r + TOUCH and _touching(px, py, vx, vy, r, s):
        return 0.0
    best = INF
    if abs(s0) > r and s0 * sv < 0.0:
        t = (abs(s0) - r) / abs(sv)
        if 0.0 <= (px + t * vx) * ux + (py + t * vy) * uy <= length:
            best = t
    # the end discs: |e + t v|^2 = r^2, e = centre - end, entered while approaching
    vv = vx * vx + vy * vy
    for ex, ey in ((px, py), (m.x - s.bx, m.y - s.by)):
        b = ex * vx + ey * vy
        k = ex * ex + ey * ey - r * r
        if b >= 0.0 or k <= 0.0:
            continue
        disc = b * b - vv * k
        if disc >= 0.0:
            t = (-b - math.sqrt(disc)) / vv
            if t < best:
                best = t
    return best


def _arc_contact(m: Motion, r: float, s: Segment, cx: float, cy: float, rho: float) -> float:
    """First entry of the centre, moving on the circle of radius ``rho`` (signed
    ``speed / turn``) round ``(cx, cy)``, into the segment's capsule (inf: none)."""
    x0, y0, a0, v, w = m
    ux, uy, length = s.ux, s.uy, s.length
    px, py = x0 - s.ax, y0 - s.ay
    if abs(py * ux - px * uy) <= r + TOUCH and _touching(px, py, v * math.cos(a0), v * math.sin(a0), r, s):
        return 0.0
    best = INF
    # the long sides: the signed distance from the segment's line is k + rho sin(phi - alpha),
    # phi the heading; its rate is v cos(phi - alpha)
    k = (cy - s.ay) * ux - (cx - s.ax) * uy
    alpha = math.atan2(ux, -uy)
    for side in (r, -r):
        q = (side - k) / rho
        if not -1.0 <= q <= 1.0:
            continue
        base = math.asin(q)
        for psi in (base, math.pi - base):
            if side * v * math.cos(psi) >= 0.0:
                continue  # leaving that side, or grazing it
            phi = alpha + psi
            t = _delay(phi, a0, w)
            if t < best:
                px, py = cx + rho * math.sin(phi) - s.ax, cy - rho * math.cos(phi) - s.ay
                if 0.0 <= px * ux + py * uy <= length:
                    best = t
    # the end discs: |e + rho (sin phi, -cos phi)|^2 = r^2, e = circle centre - end
    for ex, ey in ((cx - s.ax, cy - s.ay), (cx - s.bx, cy - s.by)):
        e = math.hypot(ex, ey)
        if e == 0.0:
            continue  # circling the end point: at a constant distance from it
        q = (r * r - e * e - rho * rho) / (2.0 * rho * e)
        if not -1.0 <= q <= 1.0:
            continue
        beta = math.atan2(-ey, ex)  # e . (sin phi, -cos phi) = |e| sin(phi + beta)
        base = math.asin(q)
        for psi in (base, math.pi - base):
            phi = psi - beta
            dx, dy = ex + rho * math.sin(phi), ey - rho * math.cos(phi)  # centre - end at phi
            if (dx * math.cos(phi) + dy * math.sin(phi)) * v >= 0.0:
                continue  # moving away from the end point, or grazing it
            t = _delay(phi, a0, w)
            if t < best:
                best = t
    return best


def _far_arc_contact(m: Motion, r: float, s: Segment) -> float:
    """:func:`_arc_contact` on a wide circle, solved in the robot's frame: the
    pose after turning theta is the start plus ``rho (sin(theta) h + (1 - cos(theta)) l)``,
    ``h`` the start's heading and ``l`` its left."""
    x0, y0, a0, v, w = m
    ux, uy, length = s.ux, s.uy, s.length
    px, py = x0 - s.ax, y0 - s.ay
    c, d = math.cos(a0), math.sin(a0)
    if abs(py * ux - px * uy) <= r + TOUCH and _touching(px, py, v * c, v * d, r, s):
        return 0.0
    rho = v / w
    best = INF
    # the long sides: the signed distance from the segment's line, k0 + rho (fh sin(theta) + fl (1 - cos(theta)))
    k0, fh, fl = py * ux - px * uy, d * ux - c * uy, c * ux + d * uy
    for side in (r, -r):
        for t in _turned(w, k0 - side, rho * fh, rho * fl):
            a = a0 + w * t
            if t < best and side * v * (math.sin(a) * ux - math.cos(a) * uy) < 0.0:
                x, y, _ = m.at(t)
                if 0.0 <= (x - s.ax) * ux + (y - s.ay) * uy <= length:
                    best = t
    # the end discs: |centre - end|^2 - r^2 = |e|^2 - r^2 + 2 rho (e.h) sin(theta)
    # + 2 rho (e.l + rho) (1 - cos(theta)), e = start - end
    for ex, ey in ((px, py), (x0 - s.bx, y0 - s.by)):
        for t in _turned(w, ex * ex + ey * ey - r * r, 2.0 * rho * (ex * c + ey * d),
                         2.0 * rho * (ey * c - ex * d + rho)):
            if t < best:
                x, y, a = m.at(t)
                if ((x - x0 + ex) * math.cos(a) + (y - y0 + ey) * math.sin(a)) * v < 0.0:
                    best = t  # approaching the end point
    return best


def _turned(w: float, k: float, s: float, c: float) -> tuple[float, ...]:
    """The times ``t`` in one turn at which ``k + s sin(theta) + c (1 - cos(theta))``
    is 0, theta = ``w t``.  With z = tan(theta / 2) that is the quadratic
    ``(k + 2c) z^2 + 2s z + k = 0``, solved without cancellation however small
    theta is (a circle's chord against its radius)."""
    a = k + 2.0 * c
    zs: tuple[float, ...]
    if a == 0.0:
        zs = (-k / (2.0 * s),) if s != 0.0 else ()
        thetas = tuple(2.0 * math.atan(z) for z in zs) + (math.pi,)
    else:
        disc = s * s - a * k
        if disc < 0.0:
            return ()
        q = -(s + math.copysign(math.sqrt(disc), s))
        zs = (q / a, k / q) if q != 0.0 else (0.0,)
        thetas = tuple(2.0 * math.atan(z) for z in zs)
    times = []
    for theta in thetas:
        if w < 0.0:
            theta = -theta
        if theta < 0.0:
            theta += TAU
        times.append(theta / abs(w))
    return tuple(times)


def _delay(phi: float, a0: float, w: float) -> float:
    """Seconds until the heading ``a0 + w t`` next equals ``phi`` (mod 2 pi)."""
    turned = math.fmod((phi - a0) if w > 0.0 else (a0 - phi), TAU)
    if turned < 0.0:
        turned += TAU
    return turned / abs(w)


def _touching(px: float, py: float, vx: float, vy: float, r: float, s: Segment) -> bool:
    """Whether a disc at ``(px, py)`` from the segment's start touches (or overlaps)
    the segment and its velocity points into it."""
    along = min(max(px * s.ux + py * s.uy, 0.0), s.length)
    dx, dy = px - along * s.ux, py - along * s.uy  # from the nearest point to the centre
    return dx * dx + dy * dy <= (r + TOUCH) ** 2 and dx * vx + dy * vy < 0.0
