"""The robot link: the wire protocol (``protocol``: messages, encoding, strict
decoding) and its transport (``transport``: JSON lines over TCP).  A leaf: it
imports only :mod:`ncs_des.errors` and the standard library (docs/robot.md)."""

from .protocol import (
    ACTIONS,
    CONTROLS,
    MAX_LINE_BYTES,
    PROTOCOL_VERSION,
    Bump,
    Error,
    Goal,
    Heartbeat,
    Hello,
    LinkClosed,
    LinkError,
    Message,
    Motor,
    Ready,
    RobotHello,
    Sensors,
    Stop,
    TrialStart,
    decode,
    encode,
)
from .transport import Connection, Listener, connect, format_address, listen, parse_address

__all__ = [
    "ACTIONS", "CONTROLS", "MAX_LINE_BYTES", "PROTOCOL_VERSION", "Bump", "Connection", "Error", "Goal", "Heartbeat",
    "Hello", "LinkClosed", "LinkError", "Listener", "Message", "Motor", "Ready", "RobotHello", "Sensors", "Stop",
    "TrialStart", "connect", "decode", "encode", "format_address", "listen", "parse_address",
]
