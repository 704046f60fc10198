"""The simulated LinuxBot: the robot's side of the link, serving the pymunk arena
(``ncs-des robot serve``; docs/robot.md).

* :class:`LinuxBot` is one robot's behaviour, with no socket and no clock: it
  answers the learner's messages and, as its robot time is advanced
  (:meth:`LinuxBot.advance_to`), says what it sends then -- a sensors message every
  sample period, a bump or a goal when the arena's drive meets one, a ready when
  the arena's own reflex (``bump_reflex``, ``goal_reflex``) is over, and a heartbeat
  when nothing else was sent for ``heartbeat_ms``.  How the arena's physics gets to
  a robot time is the ``[world] physics``'s (:data:`DRIVES`): :class:`EventDrive`
  (``"events"``, the default) puts the robot where its motion has taken it, in
  closed form, and knows the motion's first contact in advance, so robot time
  jumps from one due thing to the next and every message has its exact robot
  time; :class:`SteppedDrive` (``"stepped"``) runs whole physics steps and looks
  for a contact after each.
* :func:`serve_connection` drives one :class:`LinuxBot` over a
  :class:`~ncs_des.link.transport.Connection` in step with the wall clock
  (robot ms = wall seconds since the hello x 1000 x ``speed``), sleeping until
  :meth:`LinuxBot.next_due` or a message, with the faults of :class:`Faults`
  (latency, jitter, dropped sensors and heartbeats, a disconnect).
* :class:`Server` accepts learners on a listener, one thread per connection, each
  with an arena of its own.

Robot time starts at 0 with the hello.  The sensor grid (every ``sample_period_ms``)
starts at the hello and starts again at each ``trial_start`` and each ``ready``,
both of which are followed at once by a sensors message.  A reflex runs the
arena's reflex at the contact (the pose jumps to its end, so sensors during a
reflex read the pose after it) and takes the reflex's time of robot time; motor
commands in it are ignored, and after ``ready`` the motors are off until the next
motor command.  Changes of the scenario (``set_box``...) are not the robot's: the
server keeps its arena as the ``[world]`` table built it.
"""

from __future__ import annotations

import collections
import contextlib
import math
import random
import threading
import time
from dataclasses import dataclass
from typing import Any, TypeVar

from ...errors import ScenarioError
from ...kernel.outcomes import Cause
from ...link import protocol as wire
from ...link.transport import Connection, Listener
from ..arena.config import ArenaConfig
from ..arena.events import EventArena
from ..arena.physics import BUMPERS
from ..arena.stepped import SteppedArena

_M = TypeVar("_M", bound=wire.Message)
ROBOT_NAME = "linuxbot-sim"
#: the names of the readings a sensors message carries (light L, C, R; then IR L, C, R)
LIGHT_NAMES = ("light0", "light1", "light2")
IR_NAMES = ("ir0", "ir1", "ir2")
#: the simulated robot's heartbeat period, robot milliseconds
HEARTBEAT_MS = 500
#: the keys of a ``kind = "robot"`` [world] that are the link's, left out of the arena's
LINK_KEYS = ("address", "connect_timeout_s", "silence_timeout_s", "heartbeat_s", "strict_realtime")
#: wall seconds the server waits for a learner's hello before it gives up on the connection
HELLO_TIMEOUT_S = 10.0


def input_names(ir: bool) -> tuple[str, ...]:
    """The hello's ``inputs`` of an arena with (``ir``) or without IR."""
    return LIGHT_NAMES + (IR_NAMES if ir else ())


def arena_table(world: Any, source: str) -> dict:
    """A scenario's ``[world]`` table as the arena's: of kind ``robot``, without
    :data:`LINK_KEYS` and as kind ``arena``; of kind ``arena``, as it is.  Validate
    the result with ``ArenaConfig.model_validate``.  ``ScenarioError`` (naming
    ``source``) for anything but a table of one of those two kinds."""
    if not isinstance(world, dict):
        raise ScenarioError(f"{source}: world: expected a [world] table of kind \"robot\" or \"arena\"")
    kind = world.get("kind")
    if kind not in ("robot", "arena"):
        raise ScenarioError(f"{source}: world.kind: the simulated LinuxBot serves an arena: expected \"robot\" "
                            f"or \"arena\", got {kind!r}")  # fmt: skip
    return {**{k: v for k, v in world.items() if k not in LINK_KEYS}, "kind": "arena"}


def table_address(world: Any) -> str | None:
    """A ``[world]`` table's ``address`` (None when it has none)."""
    address = world.get("address") if isinstance(world, dict) else None
    return address if isinstance(address, str) else None


class SteppedDrive:
    """``physics = "stepped"``: the arena's physics in whole physics steps
    (:class:`~ncs_des.worlds.arena.stepped.SteppedArena`), robot time a whole
    number of them (ms).  The wheels are polled for a contact at every step."""

    def __init__(self, cfg: ArenaConfig):
        self.arena = SteppedArena(cfg)
        self.dt = cfg.physics_dt_ms
        self._wheels: tuple[int, float | None] | None = None  # (action, sharpness) while they turn

    @property
    def moving(self) -> bool:
        return self._wheels is not None

    def floor(self, t_ms: float) -> float:
        """The last whole physics step at or before ``t_ms``."""
        return int(math.floor(t_ms / self.dt + 1e-9)) * self.dt

    def ceil(self, t_ms: float) -> float:
        """The first whole physics step at or after ``t_ms`` (a whole number of ms)."""
        return -(-int(t_ms) // self.dt) * self.dt

    def wheels(self, now: float, action: int | None, sharpness: float | None = None) -> None:
        """From ``now`` the wheels run ``action`` (None: off)."""
        self._wheels = None if action is None else (action, sharpness)

    def contact_due(self, now: float) -> float:
        """When a contact may next begin, the wheels turning: the next physics step."""
        return now + self.dt

    def drive(self, now: float, stop: float) -> tuple[float, Cause | None]:
        """Drive from ``now`` for the whole physics steps to ``stop`` (at least one):
        the robot time reached, and the contact met there (the wheels then off), or None."""
        assert self._wheels is not None
        action, sharpness = self._wheels
        taken, contact = self.arena.drive(action, max(1, int(stop - now) // self.dt), sharpness)
        if contact is not None:
            self._wheels = None
        return now + taken * self.dt, contact

    def bump_reflex(self) -> float:
        """The arena's bump reflex, run at once; the robot ms it takes."""
        return self.arena.bump_reflex() * self.dt

    def goal_reflex(self) -> float:
        """The arena's goal reflex, run at once; the robot ms it takes."""
        return self.arena.goal_reflex() * self.dt


class EventDrive:
    """``physics = "events"``: the arena's motion in closed form
    (:class:`~ncs_des.worlds.arena.events.EventArena`), robot time a float of ms.
    A motor command that changes the wheel speeds starts a motion and predicts its
    first contact (:meth:`EventArena.start`); nothing is stepped: driving to a
    robot time puts the robot where the motion has taken it then
    (:meth:`EventArena.move`), or at the contact, if that comes first."""

    def __init__(self, cfg: ArenaConfig):
        self.arena = EventArena(cfg)
        self._since = 0.0  # robot ms the motion started at
        self._motion: tuple[float, float] | None = None  # its (speed, turn), None at rest
        self._contact: tuple[float, float, int] | None = None  # its first contact: (robot ms, seconds in, shape type)

    @property
    def moving(self) -> bool:
        return self._motion is not None

    def floor(self, t_ms: float) -> float:
        return t_ms

    def ceil(self, t_ms: float) -> float:
        return t_ms

    def wheels(self, now: float, action: int | None, sharpness: float | None = None) -> None:
        """From ``now`` the wheels run ``action`` (None: off): a new motion, and its
        contact predicted, unless the wheel speeds are the same as they were."""
        motion = None if action is None else self.arena.motion(action, sharpness)
        if motion == self._motion:
            return
        if self._motion is not None:
            self.arena.stop((now - self._since) / 1000.0)
        self._motion, self._since, self._contact = motion, now, None
        if motion is not None:
            seconds, kind = self.arena.start(*motion)
            if seconds != math.inf:
                self._contact = (now + seconds * 1000.0, seconds, kind)

    def contact_due(self, now: float) -> float:
        """The predicted contact's robot ms (inf: none ahead)."""
        return math.inf if self._contact is None else self._contact[0]

    def drive(self, now: float, stop: float) -> tuple[float, Cause | None]:
        """Drive from ``now`` to ``stop``, or to the contact if it comes first (the robot
        stands at its exact pose, the wheels off): the robot time reached, and the contact or None."""
        contact = self._contact
        if contact is None or contact[0] > stop:
            self.arena.move((stop - self._since) / 1000.0)
            return stop, None
        at, seconds, kind = contact
        self.arena.stop(seconds)
        self._motion = self._contact = None
        return max(at, now), (Cause.GOAL if kind == BUMPERS[self.arena.lit] else Cause.BUMP)

    def bump_reflex(self) -> float:
        """The arena's bump reflex, run at once; the robot ms it takes."""
        return self.arena.bump_reflex() * 1000.0

    def goal_reflex(self) -> float:
        """The arena's goal reflex, run at once; the robot ms it takes."""
        return self.arena.goal_reflex() * 1000.0


#: the physics of each ``[world] physics``, as the robot drives it
DRIVES: dict[str, type[SteppedDrive] | type[EventDrive]] = {"stepped": SteppedDrive, "events": EventDrive}


class LinuxBot:
    """One connection's simulated robot: its arena, its clock and what it sends.

    The arena's physics is the ``[world] physics`` of ``cfg``, driven by a
    :data:`DRIVES` strategy: with ``"stepped"`` robot time ``now`` (ms since the
    hello) is always a whole number of physics steps; with ``"events"`` (the
    default) it is any float, and every message goes out at its exact robot time.
    :meth:`handle` takes a learner's message at ``now``; :meth:`advance_to` runs
    robot time on; both return the messages to send, in order, each stamped with
    its robot time.  Protocol faults of the learner are
    :class:`~ncs_des.link.protocol.LinkError` (the server answers them with an
    error message and closes).  Counters: ``trials``, ``bumps``, ``goals``,
    ``ignored`` (motor commands during a reflex)."""

    def __init__(self, cfg: ArenaConfig, speed: float = 1.0, heartbeat_ms: int = HEARTBEAT_MS,
                 name: str = ROBOT_NAME):  # fmt: skip
        self.cfg = cfg
        self.drive: SteppedDrive | EventDrive = DRIVES[cfg.physics](cfg)
        self.arena = self.drive.arena
        self.speed, self.heartbeat_ms, self.name = speed, heartbeat_ms, name
        self.period = cfg.sample_period_ms
        self.controlled = cfg.turn == "controlled"
        self.now: float = self.drive.floor(0)
        self.greeted = False
        self.trials = self.bumps = self.goals = self.ignored = 0
        self._reflex_end: float | None = None
        self._seq = 0
        self._grid = (self.now, 1)  # the sensor grid: its origin and the next sample's number
        self._last_sent = self.now

    @property
    def _next_sample(self) -> float:
        origin, k = self._grid
        return origin + k * self.period

    # ------------------------------------------------------------ messages in
    def hello(self) -> wire.RobotHello:
        """The robot's hello (robot time 0)."""
        controls = wire.CONTROLS if self.controlled else ()
        return wire.RobotHello(self.name, input_names(self.cfg.ir), wire.ACTIONS, controls, self.period,
                               float(self.speed), self.heartbeat_ms, 0.0)

    def handle(self, msg: wire.Message) -> list[wire.Message]:
        """The learner's ``msg`` at robot time ``now``: what the robot sends at once."""
        if not self.greeted:
            if not isinstance(msg, wire.Hello):
                raise wire.LinkError(f"expected the learner's hello first, got a {msg.type} message")
            if msg.protocol != wire.PROTOCOL_VERSION:
                raise wire.LinkError(f"the learner speaks protocol {msg.protocol}; "
                                     f"this robot speaks {wire.PROTOCOL_VERSION}")
            self.greeted = True
            return [self._sent(self.hello())]
        if isinstance(msg, wire.Hello):
            raise wire.LinkError("a second hello (the connection's first message is its only hello)")
        if isinstance(msg, wire.TrialStart):
            self.trials += 1
            return [self._sensors_now()]
        if isinstance(msg, wire.Motor):
            self._motor(msg)
        elif isinstance(msg, wire.Stop):
            self.drive.wheels(self.now, None)
        return []  # heartbeat: nothing to do; error: the server closes

    def _motor(self, msg: wire.Motor) -> None:
        turning = msg.index != 0
        if msg.sharpness is not None and not self.controlled:
            raise wire.LinkError(f"motor '{msg.action}': field 'sharpness': this robot's turns are fixed "
                            "(its hello's controls are []), expected none")  # fmt: skip
        if msg.sharpness is None and self.controlled and turning:
            raise wire.LinkError(f"motor '{msg.action}': field 'sharpness' missing: this robot's turns are "
                            "controlled (its hello's controls are [\"sharpness\"])")  # fmt: skip
        if self._reflex_end is not None:
            self.ignored += 1  # the reflex has the wheels until ready
            return
        self.drive.wheels(self.now, msg.index, msg.sharpness)

    # ---------------------------------------------------------- messages out
    def _sent(self, msg: _M) -> _M:
        self._last_sent = self.now
        return msg

    def _sensors_now(self, on_grid: bool = False) -> wire.Sensors:
        """A reading now: the grid's next sample (``on_grid``), or one at once, from
        which the sensor grid starts again."""
        origin, k = self._grid
        self._grid = (origin, k + 1) if on_grid else (self.now, 1)
        return self._sent(wire.Sensors(float(self.now), tuple(float(v) for v in self.arena.sense())))

    def _event(self, cls) -> wire.Message:
        self._seq += 1
        return self._sent(cls(self._seq, float(self.now)))

    def _next_heartbeat(self) -> float:
        return self.drive.ceil(self._last_sent + self.heartbeat_ms)

    def next_due(self) -> float:
        """Robot ms of the next thing the robot may send: the next sample, the reflex's
        end, the next heartbeat, or (the wheels turning) the next time a contact may
        begin (stepped: the next physics step; events: the predicted contact)."""
        due = min(self._next_sample, self._next_heartbeat())
        if self._reflex_end is not None:
            due = min(due, self._reflex_end)
        elif self.drive.moving:
            due = min(due, self.drive.contact_due(self.now))
        return max(due, self.now)

    def advance_to(self, t_ms: float) -> list[wire.Message]:
        """Run robot time on to ``t_ms`` (stepped: to the last whole physics step at or
        before it): the messages the robot sends on the way, in order."""
        target = self.drive.floor(t_ms)
        out: list[wire.Message] = []
        while self.now < target:
            stop = min(target, self._next_sample, self._next_heartbeat())
            if self._reflex_end is not None:
                self.now = min(stop, self._reflex_end)
                if self.now == self._reflex_end:
                    self._reflex_end = None
                    out.append(self._event(wire.Ready))
                    out.append(self._sensors_now())
                    continue
            elif self.drive.moving:
                self.now, contact = self.drive.drive(self.now, stop)
                if contact is not None:
                    self._contact(contact, out)
                    continue
            else:
                self.now = stop
            if self.now >= self._next_sample:
                out.append(self._sensors_now(on_grid=True))
            elif self.now >= self._next_heartbeat():
                out.append(self._sent(wire.Heartbeat(float(self.now))))
        return out

    def _contact(self, contact: Cause, out: list[wire.Message]) -> None:
        """A bump or the goal at ``now``: its message, and the arena's reflex, which takes
        its time of robot time (ready at its end)."""
        if contact is Cause.GOAL:
            self.goals += 1
            out.append(self._event(wire.Goal))
            lasts = self.drive.goal_reflex()
        else:
            self.bumps += 1
            out.append(self._event(wire.Bump))
            lasts = self.drive.bump_reflex()
        self._reflex_end = self.now + lasts
        if self._next_sample <= self.now:  # the contact fell on a sample: it is sent too
            out.append(self._sensors_now())


# -------------------------------------------------------------------- faults
@dataclass(frozen=True)
class Faults:
    """The faults the server injects on every connection: every outgoing message
    is delayed ``latency_ms`` plus a uniform ``0..jitter_ms`` (wall ms, kept in
    order); each sensors or heartbeat message is dropped with probability ``drop``
    (events never); the connection is closed ``disconnect_after_s`` wall seconds
    after its hello (None: never).  ``seed``: of the drops and the jitter (the
    connection's number is added to it)."""

    latency_ms: float = 0.0
    jitter_ms: float = 0.0
    drop: float = 0.0
    disconnect_after_s: float | None = None
    seed: int = 0

    def problem(self) -> str | None:
        """Why these faults cannot be (a flag, its value, what was expected), or None."""
        for flag, value in (("--latency", self.latency_ms), ("--jitter", self.jitter_ms)):
            if not math.isfinite(value) or not 0 <= value <= 3_600_000:
                return f"{flag} {value:g}: expected milliseconds from 0 to 3600000"
        if not math.isfinite(self.drop) or not 0 <= self.drop <= 1:
            return f"--drop {self.drop:g}: expected a probability from 0 to 1"
        if self.disconnect_after_s is not None and not (math.isfinite(self.disconnect_after_s)
                                                        and 0 < self.disconnect_after_s <= 1e9):  # fmt: skip
            return f"--disconnect-after {self.disconnect_after_s:g}: expected seconds above 0"
        return None


class _Outbox:
    """The connection's outgoing lines, each sent at its due wall time, in order, by a thread of its own
    (without latency or jitter: sent at once, by the caller)."""

    def __init__(self, conn: Connection, faults: Faults, rng: random.Random):
        self.conn, self.faults, self.rng = conn, faults, rng
        self.delayed = faults.latency_ms > 0 or faults.jitter_ms > 0
        self._queue: collections.deque[tuple[float, bytes]] = collections.deque()
        self._cv = threading.Condition()
        self._last_due = 0.0
        self._done = False
        self.error: wire.LinkError | None = None
        self._thread = threading.Thread(target=self._run, daemon=True) if self.delayed else None
        if self._thread is not None:
            self._thread.start()

    def put(self, msg: wire.Message) -> bool:
        """Send ``msg`` (or queue it, or drop it as the faults say): False if the link is gone."""
        if self.error is not None:
            return False
        if isinstance(msg, wire.Sensors | wire.Heartbeat) and self.faults.drop and self.rng.random() < self.faults.drop:
            return True
        line = wire.encode(msg)
        if not self.delayed:
            try:
                self.conn.send_line(line)
            except wire.LinkClosed as exc:
                self.error = exc
                return False
            return True
        delay = (self.faults.latency_ms + self.rng.uniform(0.0, self.faults.jitter_ms)) / 1000.0
        with self._cv:
            self._last_due = max(self._last_due, time.monotonic() + delay)  # in order
            self._queue.append((self._last_due, line))
            self._cv.notify()
        return True

    def _run(self) -> None:
        while True:
            with self._cv:
                while not self._queue and not self._done:
                    self._cv.wait()
                if not self._queue:
                    return
                due, line = self._queue[0]
                left = due - time.monotonic()
                if left > 0:
                    self._cv.wait(left)
                    continue
                self._queue.popleft()
            try:
                self.conn.send_line(line)
            except wire.LinkClosed as exc:
                self.error = exc
                return

    def close(self, flush_s: float = 0.0) -> None:
        """Stop sending (after up to ``flush_s`` wall seconds for what is queued)."""
        with self._cv:
            if flush_s <= 0:
                self._queue.clear()
            self._done = True
            self._cv.notify()
        if self._thread is not None:
            self._thread.join(flush_s + 1.0)


# ---------------------------------------------------------------- the server
def _last_command(conn: Connection) -> wire.Message | None:
    """The learner's last message but heartbeats among those it sent before the link broke and not read
    yet (each read waits 10 ms at most: they are here already or never come); None if none."""
    last = None
    with contextlib.suppress(wire.LinkError):  # its end, or a broken line: what came before it counts
        while (msg := conn.recv(0.01)) is not None:
            if not isinstance(msg, wire.Heartbeat):
                last = msg
    return last


def serve_connection(conn: Connection, cfg: ArenaConfig, speed: float = 1.0, faults: Faults | None = None,
                     number: int = 1, stopping: threading.Event | None = None) -> str:  # fmt: skip
    """Serve one learner on ``conn`` until it closes, breaks the protocol, the
    disconnect fault or ``stopping`` ends it; return the connection's one line."""
    stopping = stopping if stopping is not None else threading.Event()
    faults = faults if faults is not None else Faults()
    bot = LinuxBot(cfg, speed)
    outbox = _Outbox(conn, faults, random.Random(faults.seed + number))
    why = "closed by the learner"
    start = None
    said_stop = False  # the learner's last command was stop, the run's end: it closes next
    try:
        first = conn.recv(HELLO_TIMEOUT_S)
        if first is None:
            raise wire.LinkError(f"no hello within {HELLO_TIMEOUT_S:g} s")
        start = time.monotonic()
        for msg in bot.handle(first):
            outbox.put(msg)
        end = None if faults.disconnect_after_s is None else start + faults.disconnect_after_s
        while not stopping.is_set():
            wall = time.monotonic()
            if end is not None and wall >= end:
                why = f"disconnected after {faults.disconnect_after_s:g} s (--disconnect-after)"
                break
            for msg in bot.advance_to((wall - start) * 1000.0 * speed):
                outbox.put(msg)
            if outbox.error is not None:
                # after its stop the learner closes: a send it did not wait for meets a broken pipe or
                # a reset (whether that send or the read of its close comes first is a race; its stop
                # may still be unread), a close
                last = _last_command(conn)
                said_stop = isinstance(last, wire.Stop) if last is not None else said_stop
                why = "closed by the learner" if said_stop else f"the link broke ({outbox.error})"
                break
            wait = start + bot.next_due() / (1000.0 * speed) - time.monotonic()
            if end is not None:
                wait = min(wait, end - time.monotonic())
            got = conn.recv(min(max(wait, 0.0), 0.5))  # at most 0.5 s: a stop is seen soon
            if got is None:
                continue
            msg = got
            for out in bot.advance_to((time.monotonic() - start) * 1000.0 * speed):
                outbox.put(out)
            if isinstance(msg, wire.Error):
                why = f"the learner reported an error: {msg.message[:200]}"
                break
            if not isinstance(msg, wire.Heartbeat):
                said_stop = isinstance(msg, wire.Stop)
            for out in bot.handle(msg):
                outbox.put(out)
        else:
            why = "the server stopped"
            outbox.put(wire.Error("the simulated LinuxBot is stopping"))
        outbox.close(flush_s=0.0 if end is not None and time.monotonic() >= end else 0.2)
    except wire.LinkClosed:
        outbox.close()
        why = "closed by the learner" if bot.greeted else "closed by the learner before its hello"
    except wire.LinkError as exc:
        text = str(exc).removeprefix(f"{conn.address}: ")
        why = f"refused: {text}"
        outbox.close(flush_s=0.2)
        with contextlib.suppress(wire.LinkError):  # the learner may have gone already
            conn.send(wire.Error(text[:1000]))
    finally:
        conn.close()
    robot_s = bot.now / 1000.0
    return (f"connection {number} from {conn.address}: {why}; {robot_s:.1f} s of robot time, {bot.trials} trials, "
            f"{bot.bumps} bumps, {bot.goals} goals")  # fmt: skip


class Server:
    """The simulated LinuxBot on ``listener``: each learner that connects is served
    on a thread of its own, with a fresh arena of ``cfg``; ``say`` gets each
    connection's one line.  :meth:`serve` runs until :meth:`stop`."""

    def __init__(self, listener: Listener, cfg: ArenaConfig, speed: float = 1.0, faults: Faults | None = None,
                 say=print):  # fmt: skip
        self.listener, self.cfg, self.speed, self.say = listener, cfg, speed, say
        self.faults = faults if faults is not None else Faults()
        self.stopping = threading.Event()
        self.connections = 0
        self._threads: list[threading.Thread] = []
        self._open: set[Connection] = set()
        self._lock = threading.Lock()

    def serve(self) -> None:
        """Accept and serve learners until :meth:`stop` (then close every connection)."""
        try:
            while not self.stopping.is_set():
                conn = self.listener.accept(timeout=0.2)
                if conn is None:
                    continue
                self.connections += 1
                thread = threading.Thread(target=self._serve_one, args=(conn, self.connections), daemon=True)
                with self._lock:
                    self._open.add(conn)
                    self._threads = [t for t in self._threads if t.is_alive()] + [thread]
                thread.start()
        finally:
            self.close()

    def _serve_one(self, conn: Connection, number: int) -> None:
        try:
            line = serve_connection(conn, self.cfg, self.speed, self.faults, number, self.stopping)
        except Exception as exc:  # a bug here must not take the server down: one line, and the next learner
            line = f"connection {number} from {conn.address}: failed: {type(exc).__name__}: {exc}"
            conn.close()
        finally:
            with self._lock:
                self._open.discard(conn)
        self.say(line)

    def stop(self) -> None:
        self.stopping.set()

    def close(self, wait_s: float = 2.0) -> None:
        """Stop, close the listener and every connection, and wait (``wait_s`` at most) for their threads."""
        self.stopping.set()
        self.listener.close()
        with self._lock:
            threads = list(self._threads)
        deadline = time.monotonic() + wait_s
        for thread in threads:
            thread.join(max(0.0, deadline - time.monotonic()))
        with self._lock:
            for conn in list(self._open):
                conn.close()
