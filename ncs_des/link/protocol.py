"""The robot link's wire protocol, version 1: its messages as typed objects, their
encoding, and a strict decoding that trusts nothing (docs/robot.md).

One message is one UTF-8 JSON object on one line, ``"\\n"``-terminated, at most
:data:`MAX_LINE_BYTES` bytes with its newline; every object has ``"type"``.
:func:`encode` makes the line of a message; :func:`decode` parses a received line
into its message object, checking every field (its presence, its JSON type, that
a number is finite and in range, a list's length, a string's length), and raises
:class:`LinkError` with one line naming the message's number, its type, the field
and what was expected.  Nothing here reads a socket (:mod:`.transport` does).

Fields a peer adds beyond a message's own are refused, except those whose name
starts with ``x_`` (a lab's own extensions: ignored).  A hello of another
protocol version decodes (its ``protocol`` is any whole number >= 1) so that the
receiver can answer it with an error naming both versions.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, fields
from typing import Any, Literal

from ..errors import NcsError

PROTOCOL_VERSION = 1
#: the longest line, in bytes, its ``"\n"`` included
MAX_LINE_BYTES = 65536
#: the actions of protocol 1, in the order of the learner's action indices (the arena's)
ACTIONS = ("forward", "left", "right")
#: the continuous controls of protocol 1 (``turn = "controlled"``: the turn's sharpness)
CONTROLS = ("sharpness",)
#: the most inputs a robot may declare (and values a sensors message may carry)
MAX_INPUTS = 1024
#: the longest name (of an input, an action, a control, the robot, the client, the scenario)
MAX_NAME = 256
#: the longest error message
MAX_TEXT = 4096
#: the largest sample and heartbeat periods, robot milliseconds (an hour)
MAX_PERIOD_MS = 3_600_000
#: the fastest robot clock, times wall time
MAX_SPEED = 1e6
#: the largest count (trial numbers, event sequence numbers): 2^63 - 1
MAX_COUNT = 2**63 - 1
#: the latest robot time, milliseconds (about 31,700 years)
MAX_T_MS = 1e15
#: the prefix of the fields a lab may add to any message (ignored by the receiver)
EXTENSION_PREFIX = "x_"

Sender = Literal["robot", "learner"]


class LinkError(NcsError, ValueError):
    """The link failed or a peer broke the protocol: one line, naming the address
    (where the connection knows it), the message's number, its field and what was
    expected."""


class LinkClosed(LinkError):
    """The peer closed the connection (or it broke)."""


# ------------------------------------------------------------------ the messages
@dataclass(frozen=True)
class Hello:
    """Learner -> robot, the first message: the protocol version the learner speaks,
    its name and version (``client``), the scenario's title."""

    client: str
    scenario: str
    protocol: int = PROTOCOL_VERSION
    type = "hello"


@dataclass(frozen=True)
class RobotHello:
    """Robot -> learner, the answer to :class:`Hello`: what the robot senses and does.
    ``inputs``: the names of the readings a sensors message carries, in order;
    ``actions``: its actions, in the learner's order; ``controls``: ``("sharpness",)``
    when it takes a turn's sharpness, else empty; ``sample_period_ms``: robot
    milliseconds between two sensors messages; ``speed``: its clock's rate, times
    wall time; ``heartbeat_ms``: its heartbeat period; ``t``: robot ms (0 at hello)."""

    robot: str
    inputs: tuple[str, ...]
    actions: tuple[str, ...] = ACTIONS
    controls: tuple[str, ...] = ()
    sample_period_ms: int = 100
    speed: float = 1.0
    heartbeat_ms: int = 500
    t: float = 0.0
    protocol: int = PROTOCOL_VERSION
    type = "hello"


@dataclass(frozen=True)
class TrialStart:
    """Learner -> robot: trial ``trial`` (from 0) begins; the robot answers with a
    sensors message at once."""

    trial: int
    type = "trial_start"


@dataclass(frozen=True)
class Motor:
    """Learner -> robot: start or change the running action, ``action`` (a name of
    :data:`ACTIONS`) whose learner index is ``index``; ``sharpness`` in [0, 1] only
    with ``turn = "controlled"`` (else None, and absent from the line).  The robot
    drives it until the next motor or stop message."""

    action: str
    index: int
    sharpness: float | None = None
    type = "motor"

    @classmethod
    def of(cls, index: int, sharpness: float | None = None) -> Motor:
        """The motor message of the learner's action ``index``."""
        return cls(ACTIONS[index], index, sharpness)


@dataclass(frozen=True)
class Stop:
    """Learner -> robot: stop the motors (the end of a run)."""

    type = "stop"


@dataclass(frozen=True)
class Heartbeat:
    """Either way: I am still here.  ``t`` (robot ms) from the robot; None (absent)
    from the learner."""

    t: float | None = None
    type = "heartbeat"


@dataclass(frozen=True)
class Sensors:
    """Robot -> learner, every sample period: the readings (the hello's inputs, in order) at robot time ``t``."""

    t: float
    values: tuple[float, ...]
    type = "sensors"


@dataclass(frozen=True)
class Bump:
    """Robot -> learner: the bumpers hit at ``t``; the robot has stopped and starts
    its reflex (reverse 10 cm); motor commands are ignored until :class:`Ready`.
    ``seq``: 1, 2, 3, ... over the connection's bump, goal and ready messages."""

    seq: int
    t: float
    type = "bump"


@dataclass(frozen=True)
class Goal:
    """Robot -> learner: the lit bumper was pressed at ``t``; the lights switch and
    the robot reverses and turns 180 degrees; motor commands are ignored until :class:`Ready`."""

    seq: int
    t: float
    type = "goal"


@dataclass(frozen=True)
class Ready:
    """Robot -> learner: the reflex after a bump or the goal is over at ``t``."""

    seq: int
    t: float
    type = "ready"


@dataclass(frozen=True)
class Error:
    """Either way: what went wrong, in one line; the sender then closes."""

    message: str
    type = "error"


Message = Hello | RobotHello | TrialStart | Motor | Stop | Heartbeat | Sensors | Bump | Goal | Ready | Error
#: the messages each side sends, by type
FROM_LEARNER: dict[str, type] = {c.type: c for c in (Hello, TrialStart, Motor, Stop, Heartbeat, Error)}
FROM_ROBOT: dict[str, type] = {c.type: c for c in (RobotHello, Sensors, Bump, Goal, Ready, Heartbeat, Error)}
#: the event messages, whose ``seq`` counts 1, 2, 3, ... per connection
EVENTS = (Bump, Goal, Ready)


# ------------------------------------------------------------------- encoding
def to_dict(msg: Message) -> dict[str, Any]:
    """The JSON object of ``msg`` (a None field left out, tuples as lists)."""
    out: dict[str, Any] = {"type": msg.type}
    for f in fields(msg):
        value = getattr(msg, f.name)
        if value is None:
            continue
        out[f.name] = list(value) if isinstance(value, tuple) else value
    return out


def encode(msg: Message) -> bytes:
    """The line of ``msg``: compact JSON, UTF-8, ``"\\n"``-terminated.  The message
    is checked as :func:`decode` checks a received one (``LinkError``, "outgoing
    message", on a bad field or a line over :data:`MAX_LINE_BYTES`)."""
    if not isinstance(msg, Message):
        raise LinkError(f"outgoing message: expected a protocol message, got {type(msg).__name__}")
    obj = to_dict(msg)
    _check(obj, "outgoing message", _sender_of(msg))
    line = (json.dumps(obj, separators=(",", ":"), allow_nan=False, ensure_ascii=False) + "\n").encode("utf-8")
    if len(line) > MAX_LINE_BYTES:
        raise LinkError(f"outgoing message ({msg.type}): {len(line)} bytes, more than the {MAX_LINE_BYTES} of a line")
    return line


def _sender_of(msg: Message) -> Sender | None:
    if isinstance(msg, RobotHello | Sensors | Bump | Goal | Ready):
        return "robot"
    if isinstance(msg, Heartbeat) and msg.t is not None:
        return "robot"
    if isinstance(msg, Hello | TrialStart | Motor | Stop | Heartbeat):
        return "learner"
    return None


# ------------------------------------------------------------------- decoding
def _reject_constant(name: str):
    raise ValueError(f"{name} is not a JSON number")


def decode(line: bytes | str, n: int, sender: Sender | None = None) -> Message:
    """The message on ``line`` (bytes as received, its newline optional), the
    ``n``-th received on its connection (named in errors).  ``sender``: the side
    that sent it, ``"robot"`` or ``"learner"``: a message the other side sends is
    refused; None takes either (a hello with a ``robot`` field is the robot's, a
    heartbeat with ``t`` too).  Raises :class:`LinkError` and nothing else."""
    where = f"message {n}"
    if isinstance(line, bytes | bytearray):
        if len(line) > MAX_LINE_BYTES:
            raise LinkError(f"{where}: a line of {len(line)} bytes, more than {MAX_LINE_BYTES}")
        try:
            text = bytes(line).decode("utf-8")
        except UnicodeDecodeError as exc:
            raise LinkError(f"{where}: not UTF-8 (byte {exc.start})") from None
    elif isinstance(line, str):
        text = line
        if len(text.encode("utf-8", "surrogatepass")) > MAX_LINE_BYTES:
            raise LinkError(f"{where}: a line of more than {MAX_LINE_BYTES} bytes")
    else:
        raise LinkError(f"{where}: expected a line of bytes, got {type(line).__name__}")
    try:
        obj = json.loads(text, parse_constant=_reject_constant)
    except RecursionError:
        raise LinkError(f"{where}: not JSON (nested too deeply)") from None
    except ValueError as exc:  # JSONDecodeError, NaN/Infinity, an integer of too many digits
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise LinkError(f"{where}: not JSON ({first[:200]})") from None
    if not isinstance(obj, dict):
        raise LinkError(f"{where}: expected a JSON object, got {_json_type(obj)}")
    return _check(obj, where, sender)


def _check(obj: dict[str, Any], where: str, sender: Sender | None) -> Message:
    kind = obj.get("type")
    if "type" not in obj:
        raise LinkError(f"{where}: field 'type' missing")
    if not isinstance(kind, str):
        raise LinkError(f"{where}: field 'type': expected a string, got {_json_type(kind)}")
    if sender is None:
        if kind == "hello":
            sender = "robot" if "robot" in obj else "learner"
        elif kind == "heartbeat":
            sender = "robot" if "t" in obj else "learner"
        else:
            sender = "robot" if kind in FROM_ROBOT else "learner"
    table = FROM_ROBOT if sender == "robot" else FROM_LEARNER
    if kind not in table:
        other = FROM_LEARNER if sender == "robot" else FROM_ROBOT
        if kind in other:
            raise LinkError(f"{where}: type '{_short(kind)}' is not a message the {sender} sends "
                            f"(expected one of {', '.join(sorted(table))})")  # fmt: skip
        raise LinkError(f"{where}: unknown type '{_short(kind)}' (expected one of {', '.join(sorted(table))})")
    cls = table[kind]
    f = _Fields(obj, f"{where} ({kind})")
    msg: Message
    if cls is Hello:
        msg = Hello(f.text("client", MAX_NAME), f.text("scenario", MAX_NAME, empty=True), f.count("protocol", low=1))
    elif cls is RobotHello:
        msg = RobotHello(
            protocol=f.count("protocol", low=1), robot=f.text("robot", MAX_NAME),
            inputs=f.names("inputs", 1, MAX_INPUTS), actions=f.names("actions", 1, MAX_INPUTS),
            controls=f.names("controls", 0, MAX_INPUTS),
            sample_period_ms=f.count("sample_period_ms", low=1, high=MAX_PERIOD_MS),
            speed=f.number("speed", positive=True, high=MAX_SPEED),
            heartbeat_ms=f.count("heartbeat_ms", low=1, high=MAX_PERIOD_MS), t=f.time(),
        )  # fmt: skip
    elif cls is TrialStart:
        msg = TrialStart(f.count("trial"))
    elif cls is Motor:
        action = f.text("action", MAX_NAME)
        if action not in ACTIONS:
            raise LinkError(f"{f.where}: field 'action': expected one of {', '.join(ACTIONS)}, got '{_short(action)}'")
        index = f.count("index", high=len(ACTIONS) - 1)
        if ACTIONS[index] != action:
            raise LinkError(f"{f.where}: field 'index': expected {ACTIONS.index(action)} (the index of "
                            f"'{action}'), got {index}")  # fmt: skip
        sharpness = f.number("sharpness", low=0.0, high=1.0) if "sharpness" in obj else None
        msg = Motor(action, index, sharpness)
    elif cls is Stop:
        msg = Stop()
    elif cls is Heartbeat:
        msg = Heartbeat(f.time() if sender == "robot" else None)
    elif cls is Sensors:
        msg = Sensors(f.time(), f.numbers("values", 1, MAX_INPUTS))
    elif cls in EVENTS:
        msg = cls(f.count("seq", low=1), f.time())
    else:
        msg = Error(f.text("message", MAX_TEXT, empty=True))
    f.no_others()
    return msg


def _json_type(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return f"the number {_short(repr(value))}"
    if isinstance(value, str):
        return f"the string '{_short(value)}'"
    if isinstance(value, list):
        return "a list"
    return "an object" if isinstance(value, dict) else type(value).__name__


def _short(text: str, limit: int = 40) -> str:
    """``text`` cut for a message, its control characters escaped (one line always)."""
    text = text if len(text) <= limit else text[:limit] + "..."
    return text.encode("unicode_escape").decode("ascii")


class _Fields:
    """Takes a message's fields one by one, each checked; ``no_others`` refuses the rest."""

    def __init__(self, obj: dict[str, Any], where: str):
        self.obj, self.where = obj, where
        self.taken = {"type"}

    def _get(self, key: str) -> Any:
        if key not in self.obj:
            raise LinkError(f"{self.where}: field '{key}' missing")
        self.taken.add(key)
        return self.obj[key]

    def _bad(self, key: str, expected: str, value: Any):
        return LinkError(f"{self.where}: field '{key}': expected {expected}, got {_json_type(value)}")

    def count(self, key: str, low: int = 0, high: int = MAX_COUNT) -> int:
        value = self._get(key)
        if type(value) is not int or not low <= value <= high:
            raise self._bad(key, f"a whole number from {low} to {high}", value)
        return value

    def number(self, key: str, low: float = -math.inf, high: float = math.inf, positive: bool = False) -> float:
        value = self._get(key)
        ok = type(value) in (int, float) and math.isfinite(value) and low <= value <= high
        if not ok or (positive and value <= 0):
            span = f"above 0 and at most {high:g}" if positive else f"from {low:g} to {high:g}"
            raise self._bad(key, f"a finite number {span}", value)
        return float(value)

    def time(self) -> float:
        return self.number("t", low=0.0, high=MAX_T_MS)

    def text(self, key: str, limit: int, empty: bool = False) -> str:
        value = self._get(key)
        if not isinstance(value, str) or len(value) > limit or (not empty and not value.strip()):
            raise self._bad(key, f"a{'' if empty else ' non-empty'} string of at most {limit} characters", value)
        return value

    def names(self, key: str, least: int, most: int) -> tuple[str, ...]:
        value = self._get(key)
        if not isinstance(value, list) or not least <= len(value) <= most:
            raise self._bad(key, f"a list of {least} to {most} names", value)
        for k, name in enumerate(value):
            if not isinstance(name, str) or not name.strip() or len(name) > MAX_NAME:
                raise self._bad(f"{key}[{k}]", f"a non-empty string of at most {MAX_NAME} characters", name)
        if len(set(value)) != len(value):
            twice = next(name for k, name in enumerate(value) if name in value[:k])
            raise LinkError(f"{self.where}: field '{key}': expected distinct names, got '{_short(twice)}' twice")
        return tuple(value)

    def numbers(self, key: str, least: int, most: int) -> tuple[float, ...]:
        value = self._get(key)
        if not isinstance(value, list) or not least <= len(value) <= most:
            raise self._bad(key, f"a list of {least} to {most} numbers", value)
        for k, v in enumerate(value):
            if type(v) not in (int, float) or not math.isfinite(v):
                raise self._bad(f"{key}[{k}]", "a finite number", v)
        return tuple(float(v) for v in value)

    def no_others(self) -> None:
        for key in self.obj:
            if key not in self.taken and not key.startswith(EXTENSION_PREFIX):
                raise LinkError(f"{self.where}: unknown field '{_short(key)}' (a lab's own fields start with "
                                f"'{EXTENSION_PREFIX}')")  # fmt: skip
