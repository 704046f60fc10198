"""World kind ``robot``: a T-NCS scenario run over the robot link (the learner's side).

The robot listens at ``[world] address``; the run connects to it once per
replicate, when the run asks for its clock (:meth:`RobotWorld.clock`), and
checks the robot's hello against the scenario (its inputs, actions, controls
and sample period; every mismatch is named, on one line).  Building the world
connects to nothing, so ``ncs-des validate`` of a robot scenario needs no robot.

Time is the robot's: the run's SimPy clock is a
:class:`simpy.rt.RealtimeEnvironment` (one tick a millisecond of robot time,
``factor = tick_seconds / speed``, ``speed`` from the hello; not strict).  A
reader thread parses every line the robot sends into a queue (and sends the
learner's heartbeats); the SimPy side drains the queue -- at each stretch of
an action a small process polls it every few milliseconds of robot time -- and
triggers the world's events:

* ``bump`` triggers the running stretch's event (:meth:`act`) with a
  ``Cause.BUMP`` outcome; ``ready`` then ends the reflex (:meth:`reflex`),
  whose robot time (``ready.t - bump.t``) belongs to the action;
* ``goal`` triggers it with the reward and ``terminated``; its ``ready``
  (the turnaround) belongs to no trial;
* ``sensors`` is the newest reading (:meth:`observe`); a kernel sample with
  no reading since the last one counts as a ``stale_samples`` of the trial.

An overrun -- the learner more than one sample period behind the robot's
clock when it drives the next stretch -- is counted per trial (``overruns``);
``strict_realtime`` makes the first one end the run.  A robot that cannot be
reached, closes the connection or falls silent for ``silence_timeout_s`` is
lost: :class:`~ncs_des.errors.LinkLost`, one line.  A robot world checkpoints
every trial (:attr:`RobotWorld.checkpoints_every_trial`), so a lost robot
leaves the run checkpointed at its last trial boundary and ``--resume``
continues it.  A message out of the protocol's spec ends the run with one line
naming the address and the message's number.
"""

from __future__ import annotations

import json
import math
import queue
import socket
import threading
import time
import weakref
from typing import Any, ClassVar

import numpy as np
import simpy
import simpy.rt

from ...errors import LinkLost, NcsError, ScenarioError
from ...kernel.outcomes import Cause, Outcome
from ...kernel.world import TimedWorld
from ..arena.config import ArenaConfig, SwapInputs
from ..arena.physics import ACTION_NAMES
from ..arena.world import optimal_time
from .config import ADDRESS, RobotConfig

PROTOCOL_VERSION = 1
#: the longest line either side may send, bytes (the newline included)
MAX_LINE = 65536
#: the SimPy side looks at the robot's messages this often while an action runs, robot milliseconds
POLL_TICKS = 5
CLIENT = "ncs-des"
LIGHT_NAMES = ("light0", "light1", "light2")
IR_NAMES = ("ir0", "ir1", "ir2")
ROBOT_TYPES = ("hello", "sensors", "bump", "goal", "ready", "heartbeat", "error")


class OutOfSpec(ValueError):
    """A robot message that is not the protocol's: the field and what was expected."""


# ------------------------------------------------------------------ messages
def _number(msg: dict, key: str, low: float = -math.inf) -> float:
    value = msg.get(key)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise OutOfSpec(f"field {key!r}: expected a number, got {_shown(value)}")
    if not math.isfinite(value) or value < low:
        raise OutOfSpec(f"field {key!r}: expected a finite number >= {low:g}, got {value!r}")
    return float(value)


def _whole(msg: dict, key: str, low: int = 0) -> int:
    value = msg.get(key)
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise OutOfSpec(f"field {key!r}: expected a whole number >= {low}, got {_shown(value)}")
    return value


def _names(msg: dict, key: str) -> list[str]:
    value = msg.get(key)
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise OutOfSpec(f"field {key!r}: expected a list of names, got {_shown(value)}")
    return value


def _shown(value) -> str:
    text = "nothing (missing)" if value is None else json.dumps(value)
    return text if len(text) <= 60 else text[:57] + "..."


def decode(line: bytes) -> dict:
    """One robot -> learner line as a checked message (a dict with ``type`` and its
    fields, numbers as floats); :class:`OutOfSpec` names what is wrong."""
    try:
        msg = json.loads(line.decode("utf-8"), parse_constant=_no_constant)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise OutOfSpec(f"not a JSON object ({type(exc).__name__}: {str(exc)[:80]})") from None
    if not isinstance(msg, dict):
        raise OutOfSpec(f"expected a JSON object, got {_shown(msg)}")
    kind = msg.get("type")
    if kind not in ROBOT_TYPES:
        raise OutOfSpec(f"field 'type': expected one of {', '.join(ROBOT_TYPES)}, got {_shown(kind)}")
    if kind == "error":
        if not isinstance(msg.get("message"), str):
            raise OutOfSpec(f"field 'message': expected a string, got {_shown(msg.get('message'))}")
        return msg
    msg["t"] = _number(msg, "t", 0.0)
    if kind == "hello":
        _whole(msg, "protocol", 0)
        for key in ("inputs", "actions", "controls"):
            _names(msg, key)
        if not isinstance(msg.get("robot"), str):
            raise OutOfSpec(f"field 'robot': expected a string, got {_shown(msg.get('robot'))}")
        msg["sample_period_ms"] = _number(msg, "sample_period_ms", 0.0)
        msg["speed"] = _number(msg, "speed", 0.0)
        if msg["speed"] <= 0:
            raise OutOfSpec(f"field 'speed': expected a number > 0, got {msg['speed']!r}")
        msg["heartbeat_ms"] = _number(msg, "heartbeat_ms", 0.0)
    elif kind == "sensors":
        values = msg.get("values")
        if not isinstance(values, list) or not all(isinstance(v, int | float) and not isinstance(v, bool)
                                                   and math.isfinite(v) for v in values):  # fmt: skip
            raise OutOfSpec(f"field 'values': expected a list of finite numbers, got {_shown(values)}")
    elif kind in ("bump", "goal", "ready"):
        _whole(msg, "seq", 1)
    return msg


def _no_constant(name: str):
    raise OutOfSpec(f"a non-finite number ({name})")


def encode(msg: dict) -> bytes:
    """One learner -> robot message as its line."""
    return json.dumps(msg, separators=(",", ":"), allow_nan=False).encode() + b"\n"


def hello_mismatches(hello: dict, cfg: RobotConfig) -> list[str]:
    """What the robot's hello says that the scenario does not, one item per field:
    the field, the robot's value and the scenario's."""
    want = {
        "protocol": PROTOCOL_VERSION,
        "inputs": list(LIGHT_NAMES + (IR_NAMES if cfg.ir else ())),
        "actions": list(ACTION_NAMES),
        "controls": ["sharpness"] if cfg.turn == "controlled" else [],
        "sample_period_ms": float(cfg.sample_period_ms),
    }
    found = []
    for key, value in want.items():
        if hello[key] != value:
            found.append(f"{key}: the robot's is {json.dumps(hello[key])}, the scenario's {json.dumps(value)}")
    return found


# ---------------------------------------------------------------- the link
class Connection:
    """One TCP connection to the robot: the socket, a reader thread that puts
    every parsed message (or the end of the link) in ``inbox`` and keeps the
    learner's heartbeat going, and :meth:`send`.  ``heard``: the wall time
    (``time.monotonic``) of the last line received."""

    def __init__(self, address: str, connect_timeout_s: float, heartbeat_s: float):
        found = ADDRESS.fullmatch(address)
        if found is None:
            raise ScenarioError(f"address: expected tcp://HOST:PORT, got {address!r}")
        self.address = address
        self.heartbeat_s = heartbeat_s
        host = found["host"].strip("[]")
        try:
            self.sock = socket.create_connection((host, int(found["port"])), timeout=connect_timeout_s)
        except TimeoutError:
            raise LinkLost(f"{address}: no robot answered within connect_timeout_s = {connect_timeout_s:g} s") from None
        except OSError as exc:
            raise LinkLost(f"{address}: cannot connect: {exc.strerror or exc} (is the robot, or "
                           "ncs-des robot serve, listening there?)") from None  # fmt: skip
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.inbox: queue.SimpleQueue = queue.SimpleQueue()
        self.heard = self.sent = time.monotonic()
        self.received = 0  # lines received (a message's number is its place: the hello is 1)
        self._lock = threading.Lock()
        self._closed = threading.Event()
        self._buffer = bytearray()

    def hello(self, scenario: str, timeout_s: float) -> dict:
        """Send the learner's hello and read the robot's, within ``timeout_s``; then start the reader."""
        self.send({"type": "hello", "protocol": PROTOCOL_VERSION, "client": f"{CLIENT} {_version()}",
                   "scenario": scenario})  # fmt: skip
        deadline = time.monotonic() + timeout_s
        line = None
        while line is None:
            left = deadline - time.monotonic()
            if left <= 0:
                raise LinkLost(f"{self.address}: the robot accepted the connection but sent no hello within "
                               f"connect_timeout_s = {timeout_s:g} s")  # fmt: skip
            self.sock.settimeout(left)
            try:
                chunk = self.sock.recv(MAX_LINE)
            except TimeoutError:
                continue
            except OSError as exc:
                raise LinkLost(f"{self.address}: the connection failed before the robot's hello ({exc})") from None
            if not chunk:
                raise LinkLost(f"{self.address}: the robot closed the connection before its hello")
            line = self._take(chunk)
        msg = self._parse(line)
        if msg["type"] == "error":
            raise NcsError(f"{self.address}: the robot refused the connection: {msg['message']}")
        if msg["type"] != "hello":
            raise NcsError(f"{self.address}: message 1 from the robot: expected its hello, got a {msg['type']!r}")
        self.sock.settimeout(min(0.05, self.heartbeat_s / 2))
        threading.Thread(target=self._read, name=f"robot link {self.address}", daemon=True).start()
        return msg

    def _take(self, chunk: bytes) -> bytes | None:
        """Buffer ``chunk``; the first whole line, if one is there now."""
        self._buffer += chunk
        end = self._buffer.find(b"\n")
        if end < 0:
            if len(self._buffer) >= MAX_LINE:
                raise NcsError(f"{self.address}: message {self.received + 1} from the robot: a line longer than "
                               f"{MAX_LINE} bytes")  # fmt: skip
            return None
        line = bytes(self._buffer[:end])
        del self._buffer[: end + 1]
        return line

    def _parse(self, line: bytes) -> dict:
        self.received += 1
        self.heard = time.monotonic()
        if len(line) >= MAX_LINE:
            raise NcsError(f"{self.address}: message {self.received} from the robot: a line longer than "
                           f"{MAX_LINE} bytes")  # fmt: skip
        try:
            msg = decode(line)
            msg["number"] = self.received
            return msg
        except OutOfSpec as exc:
            raise NcsError(f"{self.address}: message {self.received} from the robot is out of spec: {exc}") from None

    def _read(self) -> None:
        """The reader thread: lines into ``inbox`` until the link ends (then ``("closed", why)``)."""
        while not self._closed.is_set():
            try:
                chunk = self.sock.recv(MAX_LINE)
            except TimeoutError:
                chunk = None
            except OSError as exc:
                self.inbox.put(("closed", f"the connection failed ({exc})"))
                return
            if chunk == b"":
                self.inbox.put(("closed", "the robot closed the connection"))
                return
            try:
                line = self._take(chunk) if chunk else None
                while line is not None:
                    self.inbox.put(self._parse(line))
                    line = self._take(b"")
                if time.monotonic() - self.sent >= self.heartbeat_s:
                    self.send({"type": "heartbeat"})
            except NcsError as exc:
                self.inbox.put(("bad", str(exc)))
                return
            except LinkLost as exc:
                self.inbox.put(("closed", str(exc)))
                return

    def send(self, msg: dict) -> None:
        """Send one message (from either thread); a link that fails is :class:`LinkLost`."""
        line = encode(msg)
        with self._lock:
            if self._closed.is_set():
                raise LinkLost(f"{self.address}: the link is closed")
            try:
                self.sock.sendall(line)
            except OSError as exc:
                raise LinkLost(f"{self.address}: sending a {msg['type']!r} failed ({exc})") from None
            self.sent = time.monotonic()

    def close(self, goodbye: bool = True) -> None:
        """Stop the robot's motors (``goodbye``) and close the link; closing twice does nothing."""
        if self._closed.is_set():
            return
        if goodbye:
            try:
                self.send({"type": "stop"})
            except LinkLost:
                pass
        self._closed.set()
        try:
            self.sock.close()
        except OSError:
            pass


def _version() -> str:
    from ...version import __version__  # lazy: the version only when a hello is sent

    return __version__


# --------------------------------------------------------------- the world
class RobotWorld(TimedWorld[RobotConfig]):
    """World ``robot``: the phototaxis task of the arena, on a robot reached over the link.

    Public state: ``cfg``; ``link``, the :class:`Connection` once the run has
    asked for its clock (None before, and in a world built by a check)."""

    kind = "robot"
    Config = RobotConfig
    changes = (SwapInputs,)  # the learner's side swaps the readings; the lights and the box are the robot's
    default_cache = 0
    tick_seconds = 0.001
    #: the keeper checkpoints a run of this world after every trial: a lost robot leaves the last trial boundary
    checkpoints_every_trial: ClassVar[bool] = True

    def __init__(self, cfg: RobotConfig):
        self.cfg = cfg
        self.n_inputs = len(LIGHT_NAMES) + (len(IR_NAMES) if cfg.ir else 0)
        self.n_actions = len(ACTION_NAMES)
        self.controls = 1 if cfg.turn == "controlled" else 0
        self.sample_ticks = cfg.sample_period_ms
        self.max_action_ticks = cfg.max_action_ms
        self.max_trial_ticks = int(round(cfg.max_trial_seconds * 1000))
        self.link: Connection | None = None
        self.speed = 1.0
        self.trial = 0  # trials started (the next trial_start's number)
        self._order = list(range(self.n_inputs))  # the learner's input k is the robot's reading _order[k]
        self._env: Any = None
        self._origin = 0.0  # the env tick of robot time 0
        self._reading: np.ndarray | None = None
        self._fresh = False
        self._seq = 0
        self._motor: tuple | None = None  # the last motor command sent this trial
        self._contact: Any = None  # (event, stretch start tick) of the running stretch
        self._stretch = 0  # stretch number: a poller of an older stretch stops
        self._reflex: Any = None  # (event, contact message, tick) while a reflex runs
        self._ready: dict | None = None  # a "ready" that came before reflex() asked for it
        self._struck: dict | None = None  # a bump/goal that came with no stretch waiting
        self._overruns = 0
        self._stale = 0

    @classmethod
    def from_config(cls, cfg: RobotConfig, base_dir=None, rng=None) -> RobotWorld:
        return cls(cfg)

    # ------------------------------------------------------------ its state
    def save_state(self) -> dict:
        """``trial``: the trials started; ``order``: the readings' order after the
        ``swap_inputs`` changes applied.  The link is no state, and the robot's pose is the robot's."""
        return {"trial": self.trial, "order": list(self._order)}

    def load_state(self, state: dict) -> None:
        trial, order = state["trial"], state["order"]
        if isinstance(trial, bool) or not isinstance(trial, int) or trial < 0:
            raise ValueError(f"trial: expected a whole number >= 0, got {trial!r}")
        if not isinstance(order, list) or sorted(order) != list(range(self.n_inputs)):
            raise ValueError(f"order: expected a permutation of 0..{self.n_inputs - 1}, got {order!r}")
        self.trial = trial
        self._order = [int(k) for k in order]

    # ------------------------------------------------------------ the clock
    def clock(self, initial_time: int) -> simpy.Environment:
        """Connect to the robot (hello checked against the scenario) and return the run's
        realtime clock at ``initial_time``, running at the robot's speed."""
        self._connect()
        env = simpy.rt.RealtimeEnvironment(initial_time=initial_time, factor=self.tick_seconds / self.speed,
                                           strict=False)  # fmt: skip
        self._env = env
        return env

    def _connect(self) -> None:
        if self.link is not None:
            return
        cfg = self.cfg
        link = Connection(cfg.address, cfg.connect_timeout_s, cfg.heartbeat_s)
        try:
            hello = link.hello(getattr(cfg, "title", "") or "", cfg.connect_timeout_s)
            wrong = hello_mismatches(hello, cfg)
            if wrong:
                raise ScenarioError(f"{cfg.address}: the robot {hello['robot']!r} does not fit the scenario's "
                                    f"[world]: {'; '.join(wrong)}")  # fmt: skip
        except BaseException:
            link.close(goodbye=False)
            raise
        self.link = link
        self.speed = hello["speed"]
        weakref.finalize(self, link.close)

    def close(self) -> None:
        """Stop the robot and close the link (a run's end; the world can connect again)."""
        if self.link is not None:
            self.link.close()
            self.link = None

    # ----------------------------------------------------------- messages
    def _silent(self) -> float:
        assert self.link is not None
        return time.monotonic() - self.link.heard

    def _lost(self, why: str) -> LinkLost:
        kept = f"after trial {self.trial - 2}" if self.trial >= 2 else "of no trial yet"
        return LinkLost(f"{self.cfg.address}: {why} in trial {self.trial - 1}; the run keeps its checkpoint "
                        f"{kept} (--resume continues it once the robot is back)")  # fmt: skip

    def _handle(self, msg) -> None:
        """One message (or the link's end) from the reader thread, on the SimPy side."""
        if isinstance(msg, tuple):
            kind, why = msg
            if kind == "bad":
                raise NcsError(why)
            assert self.link is not None
            self.link.close(goodbye=False)
            raise self._lost(why)
        kind = msg["type"]
        if kind == "sensors":
            values = msg["values"]
            if len(values) != self.n_inputs:
                raise NcsError(f"{self.cfg.address}: message {msg.get('number', '?')} from the robot is out of spec: "
                               f"field 'values': expected {self.n_inputs} readings, got {len(values)}")
            reading = np.array(values, dtype=np.float64)
            self._reading = reading[self._order]
            self._fresh = True
        elif kind in ("bump", "goal", "ready"):
            if msg["seq"] != self._seq + 1:
                raise NcsError(f"{self.cfg.address}: the robot's {kind} has seq {msg['seq']}, expected "
                               f"{self._seq + 1}: an event message was lost")  # fmt: skip
            self._seq = msg["seq"]
            if kind == "ready":
                self._on_ready(msg)
            else:
                self._on_contact(msg)
        elif kind == "error":
            raise self._lost(f"the robot reported an error: {msg['message']}")
        elif kind == "hello":
            raise NcsError(f"{self.cfg.address}: the robot sent a second hello")

    def _tick(self, t: float) -> int:
        return int(round(self._origin + t))

    def _on_contact(self, msg: dict) -> None:
        env = self._env
        if self._contact is None or self._contact[0].triggered:
            self._struck = msg  # between stretches: the next stretch takes it at once
            self._reflex = [None, msg, env.now]
            return
        event, start = self._contact
        ran = int(env.now - start)
        duration = min(max(self._tick(msg["t"]) - start, 0), ran)
        if msg["type"] == "bump":
            event.succeed(Outcome(0.0, False, duration, Cause.BUMP))
        else:
            event.succeed(Outcome(self.cfg.reward, True, duration, Cause.GOAL))
        self._contact = None
        self._reflex = [None, msg, env.now]
        self._motor = None  # the robot ignores motors until ready, then waits for one

    def _on_ready(self, msg: dict) -> None:
        if self._reflex is None:
            raise NcsError(f"{self.cfg.address}: the robot sent ready (seq {msg['seq']}) with no bump or goal before it")
        event, contact, at = self._reflex
        if event is None:
            self._ready = msg
            return
        self._finish_reflex(event, contact, at, msg)

    def _finish_reflex(self, event, contact: dict, at, ready: dict) -> None:
        ticks = 0
        if contact["type"] == "bump":
            ticks = min(max(int(round(ready["t"] - contact["t"])), 0), int(self._env.now - at))
        self._reflex = None
        self._ready = None
        event.succeed(ticks)

    def _drain(self) -> None:
        assert self.link is not None
        inbox = self.link.inbox
        while True:
            try:
                msg = inbox.get_nowait()
            except queue.Empty:
                break
            self._handle(msg)
        if self._silent() > self.cfg.silence_timeout_s:
            raise self._lost(f"the robot fell silent (no message for silence_timeout_s = "
                             f"{self.cfg.silence_timeout_s:g} s)")

    def _wait_for_reading(self) -> None:
        """Block (outside SimPy's time) until a reading comes."""
        self._fresh = False
        self._wait(lambda: self._fresh)

    def _wait(self, done) -> None:
        """Block (outside SimPy's time) handling messages until ``done()``, the robot
        being silent at most ``silence_timeout_s``."""
        assert self.link is not None
        while not done():
            left = self.cfg.silence_timeout_s - self._silent()
            try:
                msg = self.link.inbox.get(timeout=max(left, 0.001))
            except queue.Empty:
                self._drain()  # raises once the silence is long enough
                continue
            self._handle(msg)

    def _poll(self, env, stretch: int, ticks: int | None):
        """A SimPy process: drain the robot's messages every :data:`POLL_TICKS` while stretch
        ``stretch`` runs (``ticks`` long; None: until the reflex is over)."""
        step = max(1, min(POLL_TICKS, self.sample_ticks))
        end = None if ticks is None else env.now + ticks
        while end is None or env.now + step < end:  # (not at the stretch's end: the next stretch drains first)
            yield env.timeout(step)
            if self._stretch != stretch:
                return
            self._drain()
            if ticks is None and self._reflex is None:
                return

    # --------------------------------------------------------- the surface
    def reset(self) -> np.ndarray:
        """Send ``trial_start`` and return the robot's answer, its first reading."""
        if self.link is None:
            self._connect()  # (a driver that did not ask for the clock: the link all the same)
        assert self.link is not None
        self._drain()
        self._struck = None  # a bump or goal after the trial's end belongs to no trial: its reflex is waited out
        if self._reflex is not None:
            self._wait(lambda: self._ready is not None)
        self._reflex = self._ready = None
        self.link.send({"type": "trial_start", "trial": self.trial})
        self.trial += 1
        self._motor = None
        self._contact = None
        self._struck = None
        self._overruns = self._stale = 0
        self._wait_for_reading()
        self._fresh = False
        if self._env is not None:
            env = self._env
            if isinstance(env, simpy.rt.RealtimeEnvironment):
                env.sync()  # the trial starts now: a lag behind the wall clock is forgiven
        assert self._reading is not None
        return self._reading.copy()

    def observe(self) -> np.ndarray:
        """The newest reading (a fresh array); a sample with none since the last counts as stale."""
        if not self._fresh:
            self._stale += 1
        self._fresh = False
        assert self._reading is not None
        return self._reading.copy()

    def act(self, env, action: int, ticks: int, controls=None):
        """Send a motor command if the action (or its sharpness) changed, and return the
        stretch's event: it fires at the robot's bump or goal, if one comes in the ``ticks``."""
        if self._env is None:
            self._env = env
        self._check_realtime(env)
        motor: tuple = (action,)
        msg: dict[str, Any] = {"type": "motor", "action": ACTION_NAMES[action], "index": int(action)}
        if self.controls:
            if controls is None or len(controls) != 1:
                raise NcsError("world.turn = \"controlled\": every action needs a turn sharpness from the learner "
                               "(learner.plugins.select_action = \"roulette_controls\", and "
                               "params.any_positive.controls = 1)")  # fmt: skip
            sharpness = min(max(float(controls[0]), 0.0), 1.0)
            msg["sharpness"] = sharpness
            motor = (action, sharpness)
        assert self.link is not None
        if motor != self._motor:
            self.link.send(msg)
            self._motor = motor
        self._stretch += 1
        event = env.event()
        self._contact = (event, env.now)
        if self._struck is not None:  # a bump or goal that came between two stretches ends this one at once
            struck, self._struck = self._struck, None
            self._on_contact(struck)
        else:
            self._drain()
        if not event.triggered:
            env.process(self._poll(env, self._stretch, ticks))
        return event

    def advance(self, env, action: int, ticks: int, controls=None):
        raise NotImplementedError("a robot world is driven by act() and reflex() (the kernel's lasting actions)")

    def reflex(self, env, outcome) -> simpy.Event:
        """The event of the robot's reflex after ``outcome``'s bump or goal: it fires at the
        robot's ``ready``, value the reflex's ticks that belong to the action (0 for the goal)."""
        event = env.event()
        if self._reflex is None:  # (no contact pending: nothing to wait for)
            return event.succeed(0)
        self._reflex[0] = event
        if self._ready is not None:
            self._finish_reflex(event, self._reflex[1], self._reflex[2], self._ready)
            return event
        self._stretch += 1
        env.process(self._poll(env, self._stretch, None))
        return event

    def _check_realtime(self, env) -> None:
        """Count an overrun if the learner is more than one sample period behind the wall clock."""
        if not isinstance(env, simpy.rt.RealtimeEnvironment):
            return
        behind = env.env_start + (time.monotonic() - env.real_start) / env.factor - env.now
        if behind > self.sample_ticks:
            self._overruns += 1
            if self.cfg.strict_realtime:
                raise NcsError(f"{self.cfg.address}: world.strict_realtime: the learner fell {behind:.0f} ms of robot "
                               f"time behind the robot (more than sample_period_ms = {self.sample_ticks}) in trial "
                               f"{self.trial - 1}")  # fmt: skip

    def trial_extras(self) -> dict:
        """``overruns``: the stretches the learner drove more than a sample period late;
        ``stale_samples``: the samples that found no reading since the last."""
        return {"overruns": self._overruns, "stale_samples": self._stale}

    def apply_change(self, change) -> None:
        """``swap_inputs``: the learner sees two readings swapped."""
        if not isinstance(change, SwapInputs):
            raise ScenarioError(f"kind: a robot world takes only swap_inputs changes, not {change.kind!r}")
        i, j = change.inputs
        for k in (i, j):
            if not 0 <= k < self.n_inputs:
                raise ScenarioError(f"inputs: input {k} does not exist (this robot has {self.n_inputs} inputs)")
        self._order[i], self._order[j] = self._order[j], self._order[i]

    def optimum(self) -> dict[str, float]:
        """``optimal_time``: the scripted controller's mean time to goal in the arena this
        scenario describes (the simulated LinuxBot's; a real robot's may differ)."""
        return {"optimal_time": optimal_time(ArenaConfig(**self.cfg.arena_table()))}
