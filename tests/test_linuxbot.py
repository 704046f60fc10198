"""The simulated LinuxBot (ncs_des/worlds/robot/linuxbot.py, ``ncs-des robot serve``; docs/robot.md).

The robot's behaviour in robot time, in process (``LinuxBot``: no socket, no clock), with each
physics; the server on loopback in a thread (``Server``), spoken to with a raw socket and the stdlib's
json; and, marked slow, the ``ncs-des robot serve`` process itself: its first line, the protocol, each
fault flag, SIGTERM.  Every wait is a socket read with a timeout; robot time is counted by the
messages' "t".

Hand-computed numbers (the arena's defaults: 0.122 m/s, 0.12 m robot radius, 0.1 m wheel base), from
(1.1, 0.85) facing north, the robot's edge 1.7 - 0.85 - 0.12 = 0.73 m from the wall:

* ``physics = "stepped"`` (10 ms physics steps): 598.4 steps of 1.22 mm, so the contact begins in step
  599, 5990 ms after the motor command; the 10 cm reversal takes ceil(0.1 / 0.00122) = 82 steps,
  820 ms; the goal's half turn on the spot at 2 x 0.122 / 0.1 = 2.44 rad/s takes ceil(pi / 0.0244) =
  129 steps, so its reflex 820 + 1290 = 2110 ms.
* ``physics = "events"`` (the default): the bump at 0.73 / 0.122 s = 5983.61 ms after the motor
  command, exactly; the reversal 0.1 / 0.122 s = 819.67 ms; the goal's reflex 819.67 + pi / 2.44 s =
  2107.21 ms.
"""

from __future__ import annotations

import json
import math
import os
import re
import select
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from ncs_des.errors import ScenarioError
from ncs_des.link import Bump, Goal, Heartbeat, Hello, LinkError, Motor, Ready, RobotHello, Sensors, Stop, TrialStart
from ncs_des.link.transport import Connection, listen
from ncs_des.worlds.arena import EventArena, SteppedArena
from ncs_des.worlds.arena.config import ArenaConfig
from ncs_des.worlds.robot.linuxbot import LINK_KEYS, Faults, LinuxBot, Server, arena_table, serve_connection

NORTH = (1.1, 0.85, 90.0)  # facing the north wall, 0.73 m from it
BUMP_MS, REVERSE_MS, GOAL_REFLEX_MS = 5990, 820, 2110  # stepped
#: events: the exact times (the arithmetic of the contact and the reflex, in their order)
E_BUMP_MS = ((1.7 - 0.12) - 0.85) / 0.122 * 1000.0  # the centre reaches the wall less the radius
E_REVERSE_MS = 0.1 / 0.122 * 1000.0
E_GOAL_REFLEX_MS = (0.1 / 0.122 + math.pi / 2.44) * 1000.0
#: the reversal's robot ms, by physics
REVERSAL = {"stepped": REVERSE_MS, "events": E_REVERSE_MS}
WAIT = 10.0  # the longest any one read waits, wall seconds


def bot(speed=1.0, physics="events", **keys) -> LinuxBot:
    robot = LinuxBot(ArenaConfig(kind="arena", physics=physics, **keys), speed=speed)
    assert robot.handle(Hello("test", "s")) == [robot.hello()]
    return robot


def kinds(messages) -> list[str]:
    return [m.type for m in messages if not isinstance(m, Sensors)]


def start_reading(**keys) -> tuple[float, ...]:
    """The reading at the arena's start pose."""
    return tuple(SteppedArena(ArenaConfig(kind="arena", **keys)).sense().tolist())


def test_the_numbers_above():
    assert [round(ms, 3) for ms in (E_BUMP_MS, E_REVERSE_MS, E_GOAL_REFLEX_MS)] == [5983.607, 819.672, 2107.21]


# ------------------------------------------------------ the robot in process
def test_hello_says_what_the_robot_senses_and_does():
    assert bot(speed=10).hello() == RobotHello("linuxbot-sim", ("light0", "light1", "light2"),
                                               ("forward", "left", "right"), (), 100, 10.0, 500, 0.0, 1)  # fmt: skip
    rich = bot(ir=True, turn="controlled", sample_period_ms=200).hello()
    assert rich.inputs == ("light0", "light1", "light2", "ir0", "ir1", "ir2")
    assert rich.controls == ("sharpness",) and rich.sample_period_ms == 200


def test_the_physics_is_the_worlds():
    assert isinstance(LinuxBot(ArenaConfig(kind="arena")).arena, EventArena)  # the default
    assert isinstance(LinuxBot(ArenaConfig(kind="arena", physics="stepped")).arena, SteppedArena)


def test_stepped_sensors_every_sample_period_from_the_hello_and_at_once_at_a_trial_start():
    robot = bot(physics="stepped")
    reading = start_reading()
    out = robot.advance_to(2000)
    assert [m.t for m in out] == [100.0 * k for k in range(1, 21)]
    assert all(isinstance(m, Sensors) and m.values == reading for m in out)
    assert robot.advance_to(2055) == [] and robot.now == 2050  # whole physics steps only
    assert robot.handle(TrialStart(0)) == [Sensors(2050.0, reading)]
    assert [m.t for m in robot.advance_to(2300)] == [2150.0, 2250.0]  # the grid starts again


def test_events_sensors_at_exact_multiples_of_the_period_from_the_hello_and_from_a_trial_start():
    robot = bot()
    reading = start_reading()
    out = robot.advance_to(2000)
    assert [m.t for m in out] == [100.0 * k for k in range(1, 21)]
    assert all(isinstance(m, Sensors) and m.values == reading for m in out)
    assert robot.advance_to(2055.25) == [] and robot.now == 2055.25  # no steps: robot time is what it is
    assert robot.handle(TrialStart(0)) == [Sensors(2055.25, reading)]
    assert [m.t for m in robot.advance_to(2400)] == [2155.25, 2255.25, 2355.25]  # the grid starts again
    assert [m.t for m in robot.advance_to(100_000)][-1] == 2055.25 + 979 * 100  # origin + k x period


def test_stepped_driving_into_a_wall_bumps_reverses_10_cm_then_ready():
    robot = bot(physics="stepped", start_pose=NORTH)
    robot.handle(Motor.of(0))
    out = robot.advance_to(20000)
    events = [m for m in out if not isinstance(m, Sensors)]
    assert events == [Bump(1, float(BUMP_MS)), Ready(2, float(BUMP_MS + REVERSE_MS))]
    x, y, heading = robot.arena.pose
    assert x == pytest.approx(1.1) and heading == pytest.approx(math.pi / 2)
    assert y == pytest.approx(0.85 + 599 * 0.00122 - 0.10, abs=1e-9)  # the reversal: 10 cm straight back
    after = [m for m in out if isinstance(m, Sensors) and m.t >= BUMP_MS + REVERSE_MS]
    assert after[0].t == BUMP_MS + REVERSE_MS  # a reading at once with ready, then the grid from there
    assert [m.t for m in after[:3]] == [6810.0, 6910.0, 7010.0]
    assert len({m.values for m in after}) == 1  # the motors are off after a reflex
    assert (robot.bumps, robot.goals) == (1, 0)


def test_events_driving_into_a_wall_bumps_at_the_exact_contact_reverses_10_cm_then_ready():
    robot = bot(start_pose=NORTH)
    robot.handle(Motor.of(0))
    assert robot.next_due() == 100.0  # the next sample
    out = robot.advance_to(20000)
    events = [m for m in out if not isinstance(m, Sensors)]
    assert events == [Bump(1, E_BUMP_MS), Ready(2, E_BUMP_MS + E_REVERSE_MS)]
    x, y, heading = robot.arena.pose
    assert (x, heading) == pytest.approx((1.1, math.pi / 2))
    assert y == pytest.approx(1.7 - 0.12 - 0.10, abs=1e-12)  # at the wall, then 10 cm straight back
    samples = [m.t for m in out if isinstance(m, Sensors)]
    ready = E_BUMP_MS + E_REVERSE_MS
    assert samples[:68] == [100.0 * k for k in range(1, 69)]  # the grid from the hello, through the reflex
    assert samples[68:71] == [ready, ready + 100, ready + 200]  # a reading at once with ready, then the grid
    assert len({m.values for m in out if isinstance(m, Sensors) and m.t >= ready}) == 1  # the motors are off
    assert (robot.bumps, robot.goals) == (1, 0)


def test_events_a_reading_while_driving_reads_the_pose_of_that_instant():
    robot = bot(start_pose=NORTH)
    robot.handle(Motor.of(0))
    out = robot.advance_to(3000)
    at = EventArena(ArenaConfig(kind="arena"))
    for m in (out[0], out[-1]):  # 100 ms and 3 s into the drive
        at.set_pose(1.1, 0.85 + 0.122 * m.t / 1000.0, math.pi / 2)
        assert m.values == pytest.approx(tuple(at.sense()), abs=1e-12)
    assert robot.arena.pose[1] == pytest.approx(0.85 + 0.366, abs=1e-12)  # the arena stands at robot time now


def test_events_a_motor_command_at_any_robot_time_predicts_its_contact_from_there():
    robot = bot(start_pose=NORTH)
    robot.advance_to(1234.5)
    robot.handle(Motor.of(0))
    robot.advance_to(2234.5)
    robot.handle(Stop())  # 0.122 m on: 0.608 m from the wall
    assert robot.arena.pose[1] == pytest.approx(0.972, abs=1e-12)
    robot.advance_to(3000.125)
    robot.handle(Motor.of(0))
    robot.advance_to(3500.0)
    robot.handle(Motor.of(0))  # the same wheel speeds: the motion and its contact hold
    out = robot.advance_to(20000)
    bump = next(m for m in out if isinstance(m, Bump))
    assert bump.t == pytest.approx(3000.125 + 0.608 / 0.122 * 1000.0, abs=1e-9)


def test_events_the_next_due_is_the_predicted_contact_not_a_physics_step():
    robot = LinuxBot(ArenaConfig(kind="arena", start_pose=NORTH, sample_period_ms=60_000), heartbeat_ms=100_000)
    robot.handle(Hello("test", "s"))
    robot.handle(Motor.of(0))
    assert robot.next_due() == E_BUMP_MS
    assert robot.advance_to(E_BUMP_MS - 1e-6) == []
    assert robot.advance_to(E_BUMP_MS) == [Bump(1, E_BUMP_MS)]
    assert robot.next_due() == E_BUMP_MS + E_REVERSE_MS  # the reflex's end
    stepped = LinuxBot(ArenaConfig(kind="arena", start_pose=NORTH, sample_period_ms=60_000, physics="stepped"),
                       heartbeat_ms=100_000)  # fmt: skip
    stepped.handle(Hello("test", "s"))
    stepped.handle(Motor.of(0))
    assert stepped.next_due() == 10  # the next physics step


@pytest.mark.parametrize("pose, action, sharpness", [
    (NORTH, 0, None), ((1.1, 0.85, 30.0), 0, None), ((1.1, 1.45, 90.0), 1, None), ((0.3, 0.3, -100.0), 2, None),
    ((1.6, 1.2, 45.0), 1, 0.1), ((1.0, 0.4, 200.0), 2, 0.05), ((1.5, 0.85, 0.0), 0, None),
])  # fmt: skip
def test_each_physics_bumps_at_the_same_time_within_a_physics_step(pose, action, sharpness):
    controlled = {"turn": "controlled"} if sharpness is not None else {}
    times = {}
    for physics in ("stepped", "events"):
        robot = bot(physics=physics, start_pose=pose, **controlled)
        robot.handle(Motor.of(action, sharpness))
        times[physics] = [(m.type, m.t) for m in robot.advance_to(60_000) if not isinstance(m, Sensors)]
    (kind, stepped), (same, exact) = times["stepped"][0], times["events"][0]
    assert kind == same and exact <= stepped <= exact + 10 + 1e-6  # the step of the contact, or the next


@pytest.mark.parametrize("physics", ["stepped", "events"])
def test_a_motor_command_during_a_reflex_is_ignored(physics):
    robot = bot(physics=physics, start_pose=NORTH)
    robot.handle(Motor.of(0))
    assert kinds(robot.advance_to(BUMP_MS + 100)) == ["bump"]
    robot.handle(Motor.of(0))  # forward again, in the reversal
    assert robot.ignored == 1
    out = robot.advance_to(BUMP_MS + 10_000)
    assert kinds(out) == ["ready"]  # no second bump: the command was not kept for after the reflex
    y = 0.85 + 599 * 0.00122 - 0.10 if physics == "stepped" else 1.7 - 0.12 - 0.10
    assert robot.arena.pose[1] == pytest.approx(y, abs=1e-9)
    robot.handle(Motor.of(0))  # after ready it drives again: into the wall, 10 cm away
    assert kinds(robot.advance_to(BUMP_MS + 20_000)) == ["bump", "ready"]


@pytest.mark.parametrize("physics, reflex_ms", [("stepped", GOAL_REFLEX_MS), ("events", E_GOAL_REFLEX_MS)])
def test_the_lit_bumper_is_the_goal_the_lights_switch_and_the_robot_turns_round(physics, reflex_ms):
    robot = bot(physics=physics)
    assert robot.arena.lit == 1
    robot.handle(TrialStart(0))
    robot.handle(Motor.of(0))
    events = [m for m in robot.advance_to(40_000) if not isinstance(m, Sensors)]
    assert [type(m) for m in events] == [Goal, Ready]
    assert events[1].t - events[0].t == pytest.approx(reflex_ms, abs=1e-9) and events[1].seq == 2
    assert robot.arena.lit == 0 and abs(robot.arena.pose[2]) == pytest.approx(math.pi)
    if physics == "events":  # the lit bumper's nearest point is 2.2 - 0.2 m; the start 0.2 + 0.05 + 0.12 m
        assert events[0].t == pytest.approx((2.2 - 0.2 - 0.12 - 0.37) / 0.122 * 1000.0, abs=1e-9)


@pytest.mark.parametrize("physics, stop_ms", [("stepped", 500), ("events", 500), ("events", 250.5)])
def test_a_turn_with_sharpness_and_stop(physics, stop_ms):
    robot = bot(physics=physics, turn="controlled")
    robot.handle(Motor.of(1, 1.0))  # on the spot: 2 x 0.122 / 0.1 = 2.44 rad/s
    robot.advance_to(stop_ms)
    x, y, heading = robot.arena.pose
    assert heading == pytest.approx(2.44 * stop_ms / 1000) and (x, y) == pytest.approx((0.37, 0.85))
    robot.handle(Stop())
    robot.advance_to(1000)
    assert robot.arena.pose[2] == pytest.approx(2.44 * stop_ms / 1000)


@pytest.mark.parametrize("physics", ["stepped", "events"])
def test_heartbeats_when_nothing_else_is_sent(physics):
    robot = bot(physics=physics, sample_period_ms=2000)
    out = robot.advance_to(4100)
    assert [(m.type, m.t) for m in out] == [("heartbeat", 500.0), ("heartbeat", 1000.0), ("heartbeat", 1500.0),
                                            ("sensors", 2000.0), ("heartbeat", 2500.0), ("heartbeat", 3000.0),
                                            ("heartbeat", 3500.0), ("sensors", 4000.0)]  # fmt: skip


def test_heartbeats_at_exact_times_with_events_and_on_physics_steps_when_stepped():
    for physics, beat in (("stepped", 4720.0), ("events", 4725.5)):
        robot = bot(physics=physics, sample_period_ms=2000)
        robot.advance_to(4225.5)
        robot.handle(TrialStart(0))  # at 4220 (stepped) or 4225.5
        assert robot.advance_to(4800) == [Heartbeat(beat)]  # 500 ms after it


@pytest.mark.parametrize("messages, words", [
    ([TrialStart(0)], "expected the learner's hello first, got a trial_start message"),
    ([Hello("c", "s", protocol=2)], "the learner speaks protocol 2; this robot speaks 1"),
    ([Hello("c", "s"), Hello("c", "s")], "a second hello"),
    ([Hello("c", "s"), Motor.of(1, 0.5)], "field 'sharpness': this robot's turns are fixed"),
])  # fmt: skip
def test_the_learners_protocol_faults(messages, words):
    robot = LinuxBot(ArenaConfig(kind="arena"))
    with pytest.raises(LinkError, match=words):
        for msg in messages:
            robot.handle(msg)


def test_a_controlled_robot_needs_a_turns_sharpness():
    robot = bot(turn="controlled")
    robot.handle(Motor.of(0))  # forward needs none
    with pytest.raises(LinkError, match="field 'sharpness' missing"):
        robot.handle(Motor.of(2))


def test_the_arena_of_a_world_table():
    table = {"kind": "robot", "address": "tcp://h:1", "silence_timeout_s": 3.0, "heartbeat_s": 0.5,
             "connect_timeout_s": 1.0, "strict_realtime": True, "ir": True, "box": True}  # fmt: skip
    assert set(LINK_KEYS) <= set(table)
    assert arena_table(table, "s.toml") == {"kind": "arena", "ir": True, "box": True}
    assert arena_table({"kind": "arena", "ir": True}, "s.toml") == {"kind": "arena", "ir": True}
    with pytest.raises(ScenarioError, match=r"s.toml: world.kind: .* expected \"robot\" or \"arena\", got 'grid'"):
        arena_table({"kind": "grid"}, "s.toml")
    with pytest.raises(ScenarioError, match="s.toml: world: expected a"):
        arena_table(None, "s.toml")


def test_faults_are_checked():
    assert Faults().problem() is None
    assert "--drop 1.5" in Faults(drop=1.5).problem()
    assert "--jitter -1" in Faults(jitter_ms=-1).problem()
    assert "--latency inf" in Faults(latency_ms=math.inf).problem()
    assert "--disconnect-after 0" in Faults(disconnect_after_s=0).problem()


# --------------------------------------------------- a raw protocol client
class Raw:
    """The learner's side with a plain socket and json: lines out, lines in, each read bounded."""

    def __init__(self, port: int):
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=WAIT)
        self.file = self.sock.makefile("rb")

    def send(self, obj) -> None:
        self.sock.sendall((json.dumps(obj) + "\n").encode())

    def recv(self):
        line = self.file.readline()
        return json.loads(line) if line else None

    def until(self, done, most: int = 2000) -> list:
        """Messages up to and with the first for which ``done(msg)``, at most ``most``."""
        got = []
        for _ in range(most):
            msg = self.recv()
            assert msg is not None, f"closed after {got[-3:]}"
            got.append(msg)
            if done(msg):
                return got
        raise AssertionError(f"no end in {most} messages: {got[-3:]}")

    def hello(self) -> dict:
        self.send({"type": "hello", "protocol": 1, "client": "raw test", "scenario": "s"})
        return self.recv()

    def close(self) -> None:
        self.file.close()
        self.sock.close()


def sensors_up_to(raw: Raw, t_ms: float) -> list[float]:
    """The "t" of the sensors messages up to robot time ``t_ms`` (read until a message past it)."""
    got = raw.until(lambda m: m.get("t", 0) > t_ms)
    return [m["t"] for m in got if m["type"] == "sensors" and m["t"] <= t_ms]


class InProcess:
    """A :class:`Server` on a loopback port, on a thread; ``lines``: its connections' lines."""

    def __init__(self, speed=20.0, faults=None, **keys):
        self.lines: list[str] = []
        listener = listen("tcp://127.0.0.1:0")
        self.port = int(listener.address.rsplit(":", 1)[1])
        self.server = Server(listener, ArenaConfig(kind="arena", **keys), speed, faults, say=self.lines.append)
        self.thread = threading.Thread(target=self.server.serve, daemon=True)
        self.thread.start()

    def stop(self) -> None:
        self.server.stop()
        self.thread.join(WAIT)
        assert not self.thread.is_alive()

    def wait_lines(self, n: int) -> list[str]:
        deadline = time.monotonic() + WAIT
        while len(self.lines) < n and time.monotonic() < deadline:
            self.thread.join(0.01)  # (a bounded wait on the server's state)
        return self.lines


@pytest.fixture
def served():
    servers = []

    def start(**kw) -> InProcess:
        servers.append(InProcess(**kw))
        return servers[-1]

    yield start
    for s in servers:
        s.stop()


@pytest.mark.parametrize("physics", ["stepped", "events"])
def test_the_server_in_process_speaks_the_protocol(served, physics):
    server = served(start_pose=list(NORTH), physics=physics)
    raw = Raw(server.port)
    hello = raw.hello()
    assert hello == {"type": "hello", "protocol": 1, "robot": "linuxbot-sim", "inputs": ["light0", "light1", "light2"],
                     "actions": ["forward", "left", "right"], "controls": [], "sample_period_ms": 100, "speed": 20.0,
                     "heartbeat_ms": 500, "t": 0.0}  # fmt: skip
    raw.send({"type": "trial_start", "trial": 0})
    first = raw.until(lambda m: m["type"] == "sensors")[-1]
    raw.send({"type": "motor", "action": "forward", "index": 0})
    got = raw.until(lambda m: m["type"] == "ready")
    bump, ready = [m for m in got if m["type"] in ("bump", "ready")]
    assert bump["seq"] == 1 and ready["seq"] == 2 and ready["t"] - bump["t"] == pytest.approx(REVERSAL[physics])
    assert bump["t"] - first["t"] >= E_BUMP_MS  # the motor command came a little after the reading
    raw.send({"type": "stop"})
    raw.close()
    line = server.wait_lines(1)[0]
    assert line.startswith("connection 1 from tcp://127.0.0.1:") and "closed by the learner" in line
    assert "1 trials, 1 bumps, 0 goals" in line


LINES = {"trial_start": {"type": "trial_start", "trial": 0}, "stop": {"type": "stop"},
         "motor": {"type": "motor", "action": "forward", "index": 0}}


def lines(*names) -> bytes:
    return b"".join((json.dumps(LINES[n]) + "\n").encode() for n in names)


class GoneAfter(Connection):
    """The server's side of a real loopback connection whose learner, as soon as the server has read
    its message of type ``after``, sends ``tail`` and closes with a reset (SO_LINGER 0), which has
    reached the server's socket (poll: hung up) before the server goes on.  With ``deaf``, every later
    read gets nothing, as if the server's send came before the read of the close.  Either way the
    server's next send meets the broken link first: the orders the race of
    test_the_server_in_process_speaks_the_protocol takes now and then, every time."""

    def __init__(self, server_side: Connection, learner: socket.socket, after: type, tail: bytes, deaf: bool):
        super().__init__(server_side.sock, "learner", server_side.address)
        self.learner, self.after, self.tail, self.deaf = learner, after, tail, deaf
        self.gone = False

    def recv(self, timeout):
        if self.gone and self.deaf:
            return None  # the close is there to read, but this read got nothing first
        msg = super().recv(timeout)
        if isinstance(msg, self.after) and not self.gone:
            self.learner.sendall(self.tail)
            self.learner.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, b"\x01\0\0\0\0\0\0\0")
            self.learner.close()
            hung_up = select.poll()
            hung_up.register(self.sock, select.POLLHUP | select.POLLERR)
            assert hung_up.poll(WAIT * 1000), "no reset reached the server"
            self.gone = True
        return msg


@pytest.mark.parametrize(("after", "tail", "deaf", "why"), [
    # after its stop, the run's end, a send broken by the learner's close is that close: the stop read ...
    (Stop, b"", True, "closed by the learner"),
    # ... or not read yet when the send broke (the server's reading after the trial start)
    (TrialStart, lines("stop"), False, "closed by the learner"),
    # before it, a broken link
    (TrialStart, lines("motor"), False, r"the link broke \({at}: the connection broke while sending \((Connection "
                                        r"reset by peer|Broken pipe)\)\)"),
], ids=["stop-read", "stop-unread", "mid-run"])  # fmt: skip
def test_a_send_broken_by_the_learners_close_after_its_stop_is_a_close(after, tail, deaf, why):
    with listen("tcp://127.0.0.1:0") as listener:
        learner = socket.create_connection(("127.0.0.1", int(listener.address.rsplit(":", 1)[1])), timeout=WAIT)
        server_side = listener.accept(WAIT)
    hello = {"type": "hello", "protocol": 1, "client": "raw test", "scenario": "s"}
    first = ["trial_start", "stop"] if after is Stop else ["trial_start"]
    learner.sendall((json.dumps(hello) + "\n").encode() + lines(*first))
    conn = GoneAfter(server_side, learner, after, tail, deaf)
    line = serve_connection(conn, ArenaConfig(kind="arena", start_pose=list(NORTH)), speed=20.0)
    assert conn.gone and conn.sent >= 1  # the hello, before the reset
    at = server_side.address
    assert re.match(f"connection 1 from {re.escape(at)}: {why.format(at=re.escape(at))}; ", line), line
    assert "1 trials, 0 bumps, 0 goals" in line


def test_the_server_refuses_an_out_of_spec_message_with_an_error(served):
    server = served()
    raw = Raw(server.port)
    raw.hello()
    raw.send({"type": "motor", "action": "left", "index": 2})
    got = raw.until(lambda m: m["type"] == "error")
    assert got[-1]["message"] == "message 2 (motor): field 'index': expected 1 (the index of 'left'), got 2"
    assert raw.recv() is None  # then it closes
    assert "refused: message 2 (motor): field 'index'" in server.wait_lines(1)[0]


def test_a_learner_of_another_protocol_gets_an_error(served):
    server = served()
    raw = Raw(server.port)
    raw.send({"type": "hello", "protocol": 2, "client": "future", "scenario": ""})
    assert raw.recv() == {"type": "error", "message": "the learner speaks protocol 2; this robot speaks 1"}
    assert raw.recv() is None
    server.wait_lines(1)


def test_each_connection_has_its_own_arena(served):
    server = served(start_pose=list(NORTH), speed=50.0)
    first, second = Raw(server.port), Raw(server.port)
    first.hello()
    second.hello()
    first.send({"type": "motor", "action": "forward", "index": 0})
    assert first.until(lambda m: m["type"] == "bump")[-1]["seq"] == 1
    second.send({"type": "trial_start", "trial": 0})
    reading = second.until(lambda m: m["type"] == "sensors")[-1]["values"]
    assert tuple(reading) == start_reading(start_pose=NORTH)  # still at the start
    first.close()
    second.close()
    assert len(server.wait_lines(2)) == 2


def test_drop_loses_sensors_never_events(served):
    server = served(start_pose=list(NORTH), speed=50.0, faults=Faults(drop=0.5, seed=3))
    raw = Raw(server.port)
    assert raw.hello()["type"] == "hello"
    got = sensors_up_to(raw, 3000)
    assert 3 <= len(got) <= 27 and set(got) <= {100.0 * k for k in range(1, 31)}  # of 30, about half
    raw.send({"type": "motor", "action": "forward", "index": 0})
    events = [m for m in raw.until(lambda m: m["type"] == "ready") if m["type"] in ("bump", "ready")]
    assert [m["seq"] for m in events] == [1, 2]
    raw.close()


def test_latency_delays_every_answer(served):
    server = served(faults=Faults(latency_ms=300, jitter_ms=50))
    raw = Raw(server.port)
    sent = time.monotonic()
    assert raw.hello()["type"] == "hello"
    assert time.monotonic() - sent >= 0.3  # the answer to the hello, 300-350 ms late
    ts = sensors_up_to(raw, 1000)
    assert ts == [100.0 * k for k in range(1, 11)]  # all of them, in order
    raw.close()


def test_disconnect_after_closes_the_connection(served):
    server = served(faults=Faults(disconnect_after_s=0.3))
    raw = Raw(server.port)
    start = time.monotonic()
    raw.hello()
    with pytest.raises(AssertionError, match="closed after"):
        raw.until(lambda m: False)
    assert time.monotonic() - start >= 0.3
    assert "disconnected after 0.3 s (--disconnect-after)" in server.wait_lines(1)[0]


# ------------------------------------------------------ ncs-des robot serve
SCENARIO = """title = "robot over the link"
[world]
kind = "robot"
address = "tcp://127.0.0.1:9"
start_pose = [1.1, 0.85, 90.0]
"""


class Served:
    """An ``ncs-des robot serve`` process on a free loopback port (its first stdout line names it)."""

    def __init__(self, folder: Path, *flags: str):
        scenario = folder / "robot.toml"
        scenario.write_text(SCENARIO)
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "ncs_des", "robot", "serve", str(scenario), "--address", "tcp://127.0.0.1:0",
             *flags], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)  # fmt: skip
        first = self.line()
        assert first.startswith("listening on tcp://127.0.0.1:"), first
        self.port = int(first.rsplit(":", 1)[1])

    def line(self) -> str:
        assert self.proc.stdout is not None
        ready, _, _ = select.select([self.proc.stdout], [], [], 20.0)
        assert ready, "no line from the server within 20 s"
        return self.proc.stdout.readline().rstrip("\n")

    def stop(self) -> tuple[int, str, str]:
        self.proc.send_signal(signal.SIGTERM)
        out, err = self.proc.communicate(timeout=20)
        return self.proc.returncode, out, err


@pytest.fixture
def serve(tmp_path):
    started = []

    def start(*flags) -> Served:
        started.append(Served(tmp_path, *flags))
        return started[-1]

    yield start
    for s in started:
        if s.proc.poll() is None:
            s.proc.kill()
            s.proc.communicate(timeout=20)


@pytest.mark.slow
@pytest.mark.parametrize("physics", ["stepped", "events"])
def test_serve_speaks_the_protocol_and_sigterm_ends_it(serve, physics):
    server = serve("--speed", "20", *(["--set", "world.physics=stepped"] if physics == "stepped" else []))
    raw = Raw(server.port)
    assert raw.hello()["speed"] == 20.0
    assert sensors_up_to(raw, 1000) == [100.0 * k for k in range(1, 11)]
    raw.send({"type": "trial_start", "trial": 0})
    raw.send({"type": "motor", "action": "forward", "index": 0})
    bump = raw.until(lambda m: m["type"] == "bump")[-1]
    raw.send({"type": "motor", "action": "forward", "index": 0})  # during the reflex: ignored
    got = raw.until(lambda m: m["type"] == "ready")
    assert got[-1]["t"] - bump["t"] == pytest.approx(REVERSAL[physics], abs=1e-9)  # events: the default
    quiet = raw.until(lambda m: m["t"] >= got[-1]["t"] + 1000)  # a second of robot time after ready
    assert not [m for m in quiet if m["type"] == "bump"]  # the ignored command did not drive it into the wall again
    assert len({tuple(m["values"]) for m in quiet if m["type"] == "sensors"}) == 1
    raw.close()
    assert server.line().startswith("connection 1 from tcp://127.0.0.1:")
    status, out, err = server.stop()
    assert status == 0 and err == ""
    assert out.splitlines() == ["ncs-des robot serve: stopped by SIGTERM after 1 connections"]


@pytest.mark.slow
def test_serve_latency(serve):
    server = serve("--speed", "10", "--latency", "400", "--jitter", "20")
    raw = Raw(server.port)
    sent = time.monotonic()
    raw.hello()
    assert time.monotonic() - sent >= 0.4
    late = []  # each reading's arrival after its robot time (robot time 0: the hello's arrival, after `sent`)
    while len(late) < 5:
        msg = raw.recv()
        assert msg is not None
        if msg["type"] == "sensors":
            late.append(time.monotonic() - (sent + msg["t"] / 1000.0 / 10.0))
    assert min(late) >= 0.4  # every message is 400-420 ms late
    raw.close()
    assert server.stop()[0] == 0


@pytest.mark.slow
def test_serve_drop(serve):
    server = serve("--speed", "50", "--drop", "0.5", "--seed", "1")
    raw = Raw(server.port)
    raw.hello()
    got = sensors_up_to(raw, 4000)
    assert 4 <= len(got) <= 36  # of 40
    raw.close()
    assert server.stop()[0] == 0


@pytest.mark.slow
def test_serve_disconnect_after(serve):
    server = serve("--disconnect-after", "0.5")
    raw = Raw(server.port)
    start = time.monotonic()
    raw.hello()
    while raw.recv() is not None:
        assert time.monotonic() - start < WAIT
    assert time.monotonic() - start >= 0.5
    assert "disconnected after 0.5 s" in server.line()
    assert server.stop()[0] == 0


@pytest.mark.slow
def test_serve_bad_flags_are_one_line(tmp_path):
    (tmp_path / "a.toml").write_text(SCENARIO)
    for flags, words in ((["--drop", "2"], "--drop 2: expected a probability from 0 to 1"),
                         (["--speed", "-1"], "--speed -1: expected a rate above 0"),
                         (["--address", "tcp://127.0.0.1"], "expected tcp://HOST:PORT"),
                         (["--set", "world.ir=3"], "world: ir:")):  # fmt: skip
        done = subprocess.run([sys.executable, "-m", "ncs_des", "robot", "serve", str(tmp_path / "a.toml"), *flags],
                              capture_output=True, text=True, timeout=60)  # fmt: skip
        assert done.returncode == 2 and done.stdout == "", (flags, done.stderr)
        assert done.stderr.count("\n") == 1 and words in done.stderr and done.stderr.startswith("ncs-des: error:")


# ------------------------------------------------------ examples/robot_side.py
ROBOT_SIDE = Path(__file__).resolve().parents[1] / "examples" / "robot_side.py"


def test_robot_side_answers_help_and_imports_no_ncs_des():
    done = subprocess.run([sys.executable, str(ROBOT_SIDE), "--help"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and "adapt the Robot class" in " ".join(done.stdout.split())
    text = ROBOT_SIDE.read_text()
    assert "ncs_des" not in text.replace("ncs-des", "") and "import numpy" not in text
    for stub in ("def read_light_sensors(", "def set_motors(", "def bumper_pressed(", "def goal_reached("):
        assert stub in text


@pytest.mark.slow
def test_robot_side_speaks_protocol_1_with_its_stub_world():
    proc = subprocess.Popen([sys.executable, str(ROBOT_SIDE), "--address", "tcp://127.0.0.1:0", "--once"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        assert proc.stdout is not None
        assert select.select([proc.stdout], [], [], 20.0)[0], "robot_side.py printed nothing in 20 s"
        first = proc.stdout.readline()
        assert first.startswith("listening on tcp://127.0.0.1:")
        raw = Raw(int(first.rsplit(":", 1)[1]))
        hello = raw.hello()
        got = RobotHello(hello["robot"], tuple(hello["inputs"]), tuple(hello["actions"]), tuple(hello["controls"]),
                         hello["sample_period_ms"], hello["speed"], hello["heartbeat_ms"], hello["t"])  # fmt: skip
        assert got == RobotHello("robot-side-example", ("light0", "light1", "light2"))  # the defaults
        raw.send({"type": "trial_start", "trial": 0})
        start = raw.until(lambda m: m["type"] == "sensors")[-1]
        raw.send({"type": "motor", "action": "forward", "index": 0})  # the stub's wall is 30 cm ahead: 2.5 s
        got = raw.until(lambda m: m["type"] == "ready", most=200)
        bump = next(m for m in got if m["type"] == "bump")
        assert (bump["seq"], got[-1]["seq"]) == (1, 2)
        assert got[-1]["t"] - bump["t"] == pytest.approx(820, abs=60)  # 10 cm back at 0.122 m/s
        assert bump["t"] - start["t"] == pytest.approx(2459, abs=150)
        readings = [m["values"] for m in got if m["type"] == "sensors"]
        assert readings[0][1] < readings[-2][1]  # the stub's light grew nearer
        raw.send({"type": "sensors", "t": 1, "values": [1]})  # out of spec from a learner
        assert raw.until(lambda m: m["type"] == "error")[-1]["message"] == "unknown type 'sensors'"
        raw.close()
        assert proc.wait(timeout=20) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.communicate(timeout=20)


def test_thymio_side_answers_help_without_tdmclient():
    script = ROBOT_SIDE.with_name("thymio_side.py")
    done = subprocess.run([sys.executable, str(script), "--help"], capture_output=True, text=True, timeout=60)
    text = " ".join(done.stdout.split())
    assert done.returncode == 0 and "UNTESTED ON HARDWARE" in text and "--tdm-addr" in text
    assert "UNTESTED ON HARDWARE" in script.read_text().split("\n", 1)[0]
