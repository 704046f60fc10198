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
its first contact, if any, is within one turn.  Broad phase: a group of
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
        """The pose ``t`` seconds into the motion, in closed form."""
        x, y, a, v, w = self
        if abs(w) < STRAIGHT:
            return x + v * t * math.cos(a), y + v * t * math.sin(a), a
        rho, b = v / w, a + w * t
        return x + rho * (math.sin(b) - math.sin(a)), y - rho * (math.cos(b) - math.cos(a)), b


class Segment(NamedTuple):
    """An obstacle segment from ``(ax, ay)`` to ``(bx, by)``; ``kind``: its collision type."""

    ax: float
    ay: float
    bx: float
    by: float
    kind: int


class Group(NamedTuple):
    """Segments inside the circle of ``radius`` round ``(cx, cy)`` (``radius`` inf: never skipped)."""

    cx: float
    cy: float
    radius: float
    segments: tuple[Segment, ...]


def first_contact(m: Motion, r: float, groups: Sequence[Group]) -> tuple[float, int]:
    """``(seconds, kind)`` of the first contact of a disc of radius ``r``
    moving as ``m`` with a segment of ``groups``, or ``(inf, 0)`` if it
    never touches one (a circle that stays clear; turning on the spot)."""
    if m.speed == 0.0:
        return INF, 0  # a disc turning on the spot sweeps nothing
    best, kind = INF, 0
    straight = abs(m.turn) < STRAIGHT
    for g in groups:
        if g.radius != INF and not _may_reach(m, r, g, straight):
            continue
        for s in g.segments:
            t = _line_contact(m, r, s) if straight else _arc_contact(m, r, s)
            if t < best:
                best, kind = t, s.kind
    return best, kind


def _may_reach(m: Motion, r: float, g: Group, straight: bool) -> bool:
    """Whether the path may come within ``r`` of the group's bounding circle."""
    reach = r + g.radius + TOUCH
    if straight:  # the ray from the pose: its nearest point to the centre
        dx, dy = math.cos(m.heading), math.sin(m.heading)
        if m.speed < 0.0:
            dx, dy = -dx, -dy
        ex, ey = g.cx - m.x, g.cy - m.y
        along = ex * dx + ey * dy
        if along < 0.0:
            return ex * ex + ey * ey <= reach * reach
        return abs(ex * dy - ey * dx) <= reach
    rho = m.speed / m.turn
    cx, cy = m.x - rho * math.sin(m.heading), m.y + rho * math.cos(m.heading)
    return abs(math.hypot(g.cx - cx, g.cy - cy) - abs(rho)) <= reach


def _line_contact(m: Motion, r: float, s: Segment) -> float:
    """First entry of the centre, moving straight, into the segment's capsule (inf: none)."""
    c, d = math.cos(m.heading), math.sin(m.heading)
    if _touching(m.x, m.y, c * m.speed, d * m.speed, r, s):
        return 0.0
    vx, vy = m.speed * c, m.speed * d
    ux, uy = s.bx - s.ax, s.by - s.ay
    length = math.hypot(ux, uy)
    ux, uy = ux / length, uy / length
    px, py = m.x - s.ax, m.y - s.ay
    best = INF
    # the long sides: the signed distance from the segment's line is s0 + t sv
    s0, sv = py * ux - px * uy, vy * ux - vx * uy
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


def _arc_contact(m: Motion, r: float, s: Segment) -> float:
    """First entry of the centre, moving on a circle, into the segment's capsule (inf: none)."""
    x0, y0, a0, v, w = m
    if _touching(x0, y0, v * math.cos(a0), v * math.sin(a0), r, s):
        return 0.0
    rho = v / w
    cx, cy = x0 - rho * math.sin(a0), y0 + rho * math.cos(a0)  # the circle's centre
    ux, uy = s.bx - s.ax, s.by - s.ay
    length = math.hypot(ux, uy)
    ux, uy = ux / length, uy / length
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


def _delay(phi: float, a0: float, w: float) -> float:
    """Seconds until the heading ``a0 + w t`` next equals ``phi`` (mod 2 pi)."""
    turned = math.fmod((phi - a0) if w > 0.0 else (a0 - phi), TAU)
    if turned < 0.0:
        turned += TAU
    return turned / abs(w)


def _touching(x: float, y: float, vx: float, vy: float, r: float, s: Segment) -> bool:
    """Whether a disc at ``(x, y)`` touches (or overlaps) the segment and its velocity points into it."""
    ux, uy = s.bx - s.ax, s.by - s.ay
    px, py = x - s.ax, y - s.ay
    along = min(max((px * ux + py * uy) / (ux * ux + uy * uy), 0.0), 1.0)
    dx, dy = px - along * ux, py - along * uy  # from the nearest point to the centre
    return dx * dx + dy * dy <= (r + TOUCH) ** 2 and dx * vx + dy * vy < 0.0
