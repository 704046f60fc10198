"""The robot's side of the ncs-des robot link, protocol 1 (docs/robot.md) -- THE PART A ROBOT'S
COMPUTER ADAPTS.

Python 3.8+ standard library only: no ncs-des, no numpy.  Copy it to the robot, replace the five
functions of ``Robot`` (marked ADAPT) with your robot's own sensor and motor calls, and run

    python3 robot_side.py --address tcp://0.0.0.0:5555

then, on the base station, ``ncs-des run scenarios/phototaxis-robot.toml --set
world.address=tcp://ROBOT:5555``.  The first line printed is ``listening on tcp://HOST:PORT``.

What it does (every message's fields are in docs/robot.md):

* listens; serves one learner at a time; answers its hello with what the robot senses and does;
* sends a ``sensors`` message every sample period (``read_light_sensors()``, then ``read_ir()``
  with ``--ir``), and one at once after ``trial_start`` and after each ``ready``;
* drives the wheels as the ``motor`` messages say (``set_motors(left, right)``, m/s) until the
  next ``motor`` or ``stop``;
* when ``bumper_pressed()``: stops, sends ``bump``, reverses 10 cm, sends ``ready``; when
  ``goal_reached()`` (the base station saw the lit bumper pressed, and switched the lights): sends
  ``goal``, reverses 10 cm, turns 180 degrees on the spot, sends ``ready``.  Motor messages in a
  reflex are ignored.  The reflexes are timed wheel commands, so sensors and heartbeats keep going;
* sends a ``heartbeat`` when nothing else went out for ``--heartbeat-ms``; stops the wheels when
  the learner falls silent for ``--learner-timeout`` seconds, or goes.

As shipped, ``Robot`` is a stub world, so that this file runs anywhere: a robot on a line, facing a
wall 30 cm ahead, with a light on the wall (the readings rise as it nears); pressing into the wall
presses the bumper.  Nothing is real about it but the protocol.
"""

from __future__ import annotations

import argparse
import json
import math
import select
import socket
import sys
import time

PROTOCOL_VERSION = 1
MAX_LINE_BYTES = 65536
ACTIONS = ["forward", "left", "right"]


class Robot:
    """The robot's body.  ADAPT: replace these five functions with the robot's own calls."""

    SPEED = 0.122  # wheel speed forward, m/s (the LinuxBot's, docs/arena.md)
    WHEEL_BASE = 0.1  # metres between the driven wheels
    REVERSE_M = 0.10  # the bump reflex: reverse this far

    def __init__(self):
        self._ahead = 0.3  # stub world: metres from the wall
        self._wheels = (0.0, 0.0)
        self._since = time.monotonic()

    def _stub_move(self):
        now = time.monotonic()
        left, right = self._wheels
        self._ahead -= (left + right) / 2 * (now - self._since)
        self._since = now

    def read_light_sensors(self) -> list:  # ADAPT: the three light sensors (left, centre, right), 0..5
        self._stub_move()
        near = max(0.0, 5.0 * (1.0 - max(self._ahead, 0.0) / 5.0))
        return [near * 0.7, near, near * 0.7]

    def read_ir(self) -> list:  # ADAPT: the three IR sensors (left, centre, right), 0..5 (with --ir)
        self._stub_move()
        return [0.0, max(0.0, 5.0 * (1.0 - self._ahead / 3.0)), 0.0]

    def set_motors(self, left: float, right: float) -> None:  # ADAPT: wheel speeds, m/s (negative: backwards)
        self._stub_move()
        self._wheels = (left, right)

    def bumper_pressed(self) -> bool:  # ADAPT: a bump switch is closed
        self._stub_move()
        return self._ahead <= 0.0

    def goal_reached(self) -> bool:  # ADAPT: the base station says the lit bumper was pressed (and switched lights)
        return False


def wheels(action: str, sharpness, speed: float) -> tuple:
    """(left, right) wheel speeds of an action: forward both at ``speed``; a turn slows the inner
    wheel to half (the fixed turn), or with a sharpness u in [0, 1] to ``speed x (1 - 2u)``."""
    inner = speed * (0.5 if sharpness is None else 1.0 - 2.0 * min(max(sharpness, 0.0), 1.0))
    return {"forward": (speed, speed), "left": (inner, speed), "right": (speed, inner)}[action]


class Session:
    """One learner's connection: the protocol, the robot's clock, its reflexes."""

    def __init__(self, sock, robot: Robot, args):
        self.sock, self.robot, self.args = sock, robot, args
        self.buffer = b""
        self.start = time.monotonic()
        self.greeted = False
        self.seq = 0
        self.last_sent = 0.0
        self.next_sample = float(args.sample_period_ms)
        self.reflex = []  # the reflex's remaining phases: (end robot ms, (left, right) or "ready")
        self.heard = time.monotonic()

    def t(self) -> float:
        """Robot milliseconds since the hello (this robot's clock runs at wall time: speed 1)."""
        return (time.monotonic() - self.start) * 1000.0

    def send(self, msg: dict) -> None:
        if msg["type"] not in ("hello", "error"):
            msg["t"] = round(self.t(), 3)
        self.sock.sendall((json.dumps(msg) + "\n").encode("utf-8"))
        self.last_sent = self.t()

    def sensors(self) -> None:
        values = list(self.robot.read_light_sensors()) + (list(self.robot.read_ir()) if self.args.ir else [])
        self.send({"type": "sensors", "values": [float(v) for v in values]})
        self.next_sample = self.t() + self.args.sample_period_ms

    def event(self, kind: str) -> None:
        self.seq += 1
        self.send({"type": kind, "seq": self.seq})

    def refuse(self, why: str) -> None:
        self.send({"type": "error", "message": why})
        raise ConnectionError(why)

    # ------------------------------------------------------------ the learner's messages
    def handle(self, line: bytes) -> None:
        try:
            msg = json.loads(line.decode("utf-8"))
        except (UnicodeDecodeError, ValueError):
            self.refuse("not a JSON line")
        if not isinstance(msg, dict) or not isinstance(msg.get("type"), str):
            self.refuse("expected a JSON object with a 'type'")
        kind = msg["type"]
        if not self.greeted:
            if kind != "hello":
                self.refuse(f"expected the learner's hello first, got a {kind} message")
            if msg.get("protocol") != PROTOCOL_VERSION:
                self.refuse(f"the learner speaks protocol {msg.get('protocol')}; this robot speaks {PROTOCOL_VERSION}")
            self.greeted = True
            self.start = time.monotonic()  # robot time 0
            inputs = ["light0", "light1", "light2"] + (["ir0", "ir1", "ir2"] if self.args.ir else [])
            self.send({"type": "hello", "protocol": PROTOCOL_VERSION, "robot": self.args.name, "inputs": inputs,
                       "actions": ACTIONS, "controls": ["sharpness"] if self.args.controlled else [],
                       "sample_period_ms": self.args.sample_period_ms, "speed": 1.0,
                       "heartbeat_ms": self.args.heartbeat_ms, "t": 0.0})  # fmt: skip
        elif kind == "trial_start":
            self.sensors()
        elif kind == "motor":
            action, sharpness = msg.get("action"), msg.get("sharpness")
            if action not in ACTIONS or msg.get("index") != ACTIONS.index(action):
                self.refuse(f"motor: expected an action of {ACTIONS} and its index, got {action!r}")
            if sharpness is not None and not (isinstance(sharpness, (int, float)) and 0 <= sharpness <= 1):
                self.refuse("motor: field 'sharpness': expected a number from 0 to 1")
            if not self.reflex:  # in a reflex the wheels are the reflex's
                self.robot.set_motors(*wheels(action, sharpness, self.robot.SPEED))
        elif kind == "stop":
            self.robot.set_motors(0.0, 0.0)
        elif kind == "error":
            raise ConnectionError(f"the learner reported an error: {msg.get('message')}")
        elif kind != "heartbeat":
            self.refuse(f"unknown type {kind!r}")

    # ------------------------------------------------------------ the robot's own doing
    def start_reflex(self, goal: bool) -> None:
        """Stop, signal, then the reflex's timed phases: reverse 10 cm (and after the goal a half turn)."""
        self.robot.set_motors(0.0, 0.0)
        self.event("goal" if goal else "bump")
        v, robot = self.robot.SPEED, self.robot
        now = self.t()
        end = now + robot.REVERSE_M / v * 1000.0
        self.reflex = [(now, (-v, -v))]
        if goal:
            self.reflex.append((end, (-v, v)))
            end += math.pi * robot.WHEEL_BASE / (2.0 * v) * 1000.0
        self.reflex.append((end, "ready"))
        self.robot.set_motors(-v, -v)

    def tick(self) -> None:
        """What is due now: the reflex's next phase, a bump, the goal, a reading, a heartbeat."""
        now = self.t()
        while self.reflex and self.reflex[0][0] <= now:
            _, what = self.reflex.pop(0)
            if what == "ready":
                self.robot.set_motors(0.0, 0.0)
                self.event("ready")
                self.sensors()
            else:
                self.robot.set_motors(*what)
        if not self.reflex and self.greeted:
            if self.robot.goal_reached():
                self.start_reflex(goal=True)
            elif self.robot.bumper_pressed():
                self.start_reflex(goal=False)
        if self.greeted and now >= self.next_sample:
            self.sensors()
        elif self.greeted and now - self.last_sent >= self.args.heartbeat_ms:
            self.send({"type": "heartbeat"})

    def run(self) -> str:
        while True:
            if time.monotonic() - self.heard > self.args.learner_timeout:
                return "the learner fell silent"
            self.tick()
            ready, _, _ = select.select([self.sock], [], [], 0.01)  # polls the bumpers every 10 ms
            if not ready:
                continue
            chunk = self.sock.recv(65536)
            if not chunk:
                return "the learner closed the connection"
            self.heard = time.monotonic()
            self.buffer += chunk
            while b"\n" in self.buffer:
                line, self.buffer = self.buffer.split(b"\n", 1)
                self.handle(line)
            if len(self.buffer) > MAX_LINE_BYTES:
                self.refuse(f"a line longer than {MAX_LINE_BYTES} bytes")


def parse_address(text: str) -> tuple:
    if not text.startswith("tcp://") or ":" not in text[6:]:
        raise SystemExit(f"robot_side.py: error: --address {text!r}: expected tcp://HOST:PORT")
    host, _, port = text[6:].rpartition(":")
    if not port.isdigit() or int(port) > 65535:
        raise SystemExit(f"robot_side.py: error: --address {text!r}: expected a port from 0 to 65535")
    return host.strip("[]"), int(port)


def build_parser() -> argparse.ArgumentParser:
    """The flags of the robot's side (an adapter adds its own)."""
    p = argparse.ArgumentParser(description="The robot's side of the ncs-des robot link, protocol 1 (docs/robot.md): "
                                            "adapt the Robot class to your robot.")  # fmt: skip
    p.add_argument("--address", default="tcp://0.0.0.0:5555", help="where to listen (port 0: any free one)")
    p.add_argument("--name", default="robot-side-example", help="the robot's name in its hello")
    p.add_argument("--sample-period-ms", type=int, default=100, help="robot ms between two readings (default 100)")
    p.add_argument("--heartbeat-ms", type=int, default=500, help="heartbeat period, ms (default 500)")
    p.add_argument("--ir", action="store_true", help="the three IR readings follow the light readings")
    p.add_argument("--controlled", action="store_true", help="turns take a sharpness (turn = \"controlled\")")
    p.add_argument("--learner-timeout", type=float, default=5.0,
                   help="stop the wheels and drop a learner silent this many seconds (default 5)")
    p.add_argument("--once", action="store_true", help="serve one learner, then exit")
    return p


def serve(args, robot) -> int:
    """Listen at ``args.address`` and serve learners, one at a time, with ``robot``'s body."""
    if args.sample_period_ms < 1 or args.heartbeat_ms < 1 or not args.learner_timeout > 0:
        raise SystemExit("robot_side.py: error: --sample-period-ms, --heartbeat-ms and --learner-timeout must be "
                         "above 0")  # fmt: skip
    host, port = parse_address(args.address)
    listener = socket.create_server((host, port), family=socket.AF_INET6 if ":" in host else socket.AF_INET)
    bound = listener.getsockname()
    print(f"listening on tcp://{'[' + host + ']' if ':' in host else host}:{bound[1]}", flush=True)
    try:
        while True:
            sock, peer = listener.accept()
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            try:
                why = Session(sock, robot, args).run()
            except (ConnectionError, OSError) as exc:
                why = str(exc) or type(exc).__name__
            finally:
                robot.set_motors(0.0, 0.0)  # never leave the wheels turning
                sock.close()
            print(f"learner {peer[0]}:{peer[1]}: {why}", flush=True)
            if args.once:
                return 0
    except KeyboardInterrupt:
        robot.set_motors(0.0, 0.0)
        print("robot_side.py: stopped", flush=True)
        return 0


def main(argv=None) -> int:
    return serve(build_parser().parse_args(argv), Robot())


if __name__ == "__main__":
    sys.exit(main())
