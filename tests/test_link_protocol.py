"""The robot link's wire protocol and its transport (ncs_des.link; docs/robot.md): messages round-trip,
decoding refuses every out-of-spec message with one line naming the message, the field and what was
expected (and raises nothing but LinkError on arbitrary bytes), and a loopback connection carries them."""

from __future__ import annotations

import json
import socket
import threading

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ncs_des import link
from ncs_des.errors import NcsError
from ncs_des.link import protocol as wire

ROBOT_HELLO = link.RobotHello("linuxbot-sim", ("light0", "light1", "light2"), ("forward", "left", "right"), (), 100,
                         10.0, 500, 0.0)  # fmt: skip
FROM_ROBOT = [
    ROBOT_HELLO,
    link.RobotHello("r", ("a",), ("forward",), ("sharpness",), 1, 0.5, 3_600_000, 12.5, protocol=2),
    link.Sensors(100.0, (0.0, 4.25, 5.0)),
    link.Sensors(1e12, (-1.5,)),
    link.Bump(1, 1234.5),
    link.Goal(2, 99.0),
    link.Ready(3, 100.0),
    link.Heartbeat(500.0),
    link.Error("the learner's hello: protocol 2, this robot speaks 1"),
    link.Error(""),
]
FROM_LEARNER = [
    link.Hello("ncs-des 0.9", "phototaxis on the robot"),
    link.Hello("c", "", protocol=7),
    link.TrialStart(0),
    link.TrialStart(2**63 - 1),
    link.Motor("forward", 0),
    link.Motor("left", 1, 0.0),
    link.Motor("right", 2, 1.0),
    link.Stop(),
    link.Heartbeat(),
    link.Error("bye"),
]


@pytest.mark.parametrize("msg", FROM_ROBOT, ids=lambda m: type(m).__name__)
def test_robot_messages_round_trip(msg):
    line = link.encode(msg)
    assert line.endswith(b"\n") and line.count(b"\n") == 1
    assert json.loads(line)["type"] == msg.type
    assert link.decode(line, 1, "robot") == msg
    assert link.decode(line, 1) == msg  # the sender inferred


@pytest.mark.parametrize("msg", FROM_LEARNER, ids=lambda m: type(m).__name__)
def test_learner_messages_round_trip(msg):
    line = link.encode(msg)
    assert link.decode(line, 1, "learner") == msg
    assert link.decode(line, 1) == msg


def test_the_lines_are_the_documented_ones():
    assert link.PROTOCOL_VERSION == 1
    assert link.encode(link.Motor.of(1, 0.25)) == b'{"type":"motor","action":"left","index":1,"sharpness":0.25}\n'
    assert link.encode(link.Motor.of(0)) == b'{"type":"motor","action":"forward","index":0}\n'  # no sharpness: absent
    assert link.encode(link.Heartbeat()) == b'{"type":"heartbeat"}\n'
    assert link.encode(link.Bump(4, 1500.0)) == b'{"type":"bump","seq":4,"t":1500.0}\n'
    assert wire.to_dict(ROBOT_HELLO) == {
        "type": "hello", "robot": "linuxbot-sim", "inputs": ["light0", "light1", "light2"],
        "actions": ["forward", "left", "right"], "controls": [], "sample_period_ms": 100, "speed": 10.0,
        "heartbeat_ms": 500, "t": 0.0, "protocol": 1,
    }  # fmt: skip


def test_decoding_is_lenient_where_the_spec_allows():
    # a C robot may print whole numbers without a point, end lines with CRLF, and add its own x_ fields
    got = link.decode(b'{"t": 100, "values": [1, 2.5, 0], "type": "sensors", "x_battery_v": 7.4}\r', 9)
    assert got == link.Sensors(100.0, (1.0, 2.5, 0.0)) and type(got.t) is float and type(got.values[0]) is float
    assert link.decode('{"type":"stop"}', 1) == link.Stop()  # a str line too


# each bad line, the side that sent it, and the words its one-line error must contain
BAD = {
    "not json": (b"{type: sensors}", "robot", ["message 7", "not JSON"]),
    "nan": (b'{"type":"sensors","t":1,"values":[NaN]}', "robot", ["not JSON", "NaN"]),
    "infinity": (b'{"type":"sensors","t":Infinity,"values":[1]}', "robot", ["not JSON", "Infinity"]),
    "overflowing float": (b'{"type":"sensors","t":1e400,"values":[1]}', "robot", ["field 't'", "finite"]),
    "huge integer": (b'{"type":"bump","seq":' + b"9" * 5000 + b',"t":1}', "robot", ["not JSON"]),
    "not utf-8": (b'{"type":"error","message":"\xff"}', "robot", ["not UTF-8"]),
    "a list": (b"[1, 2]", "robot", ["expected a JSON object", "a list"]),
    "a string": (b'"hello"', "robot", ["expected a JSON object"]),
    "empty": (b"", "robot", ["not JSON"]),
    "no type": (b'{"t":1}', "robot", ["field 'type' missing"]),
    "type not a string": (b'{"type":3}', "robot", ["field 'type'", "expected a string"]),
    "unknown type": (b'{"type":"teleport"}', "robot", ["unknown type 'teleport'"]),
    "learner's type from the robot": (b'{"type":"motor","action":"left","index":1}', "robot",
                                      ["'motor' is not a message the robot sends"]),
    "robot's type from the learner": (b'{"type":"sensors","t":1,"values":[1]}', "learner",
                                      ["'sensors' is not a message the learner sends"]),
    "missing field": (b'{"type":"sensors","t":1}', "robot", ["(sensors)", "field 'values' missing"]),
    "unknown field": (b'{"type":"ready","seq":1,"t":1,"speed":3}', "robot", ["unknown field 'speed'"]),
    "t negative": (b'{"type":"heartbeat","t":-1}', "robot", ["(heartbeat)", "field 't'", "got the number -1"]),
    "t a string": (b'{"type":"bump","seq":1,"t":"1"}', "robot", ["field 't'", "the string '1'"]),
    "t true": (b'{"type":"goal","seq":1,"t":true}', "robot", ["field 't'", "got true"]),
    "seq zero": (b'{"type":"bump","seq":0,"t":1}', "robot", ["field 'seq'", "from 1"]),
    "seq a float": (b'{"type":"ready","seq":1.0,"t":1}', "robot", ["field 'seq'", "whole number"]),
    "values empty": (b'{"type":"sensors","t":1,"values":[]}', "robot", ["field 'values'", "1 to 1024"]),
    "values too many": (b'{"type":"sensors","t":1,"values":[' + b",".join([b"1"] * 1025) + b"]}", "robot",
                        ["field 'values'"]),
    "a value null": (b'{"type":"sensors","t":1,"values":[1,null]}', "robot", ["field 'values[1]'", "null"]),
    "a value a list": (b'{"type":"sensors","t":1,"values":[[1]]}', "robot", ["field 'values[0]'"]),
    "hello inputs empty": (b'{"type":"hello","protocol":1,"robot":"r","inputs":[],"actions":["forward"],'
                           b'"controls":[],"sample_period_ms":100,"speed":1,"heartbeat_ms":500,"t":0}', "robot",
                           ["(hello)", "field 'inputs'"]),
    "hello inputs twice": (b'{"type":"hello","protocol":1,"robot":"r","inputs":["a","a"],"actions":["forward"],'
                           b'"controls":[],"sample_period_ms":100,"speed":1,"heartbeat_ms":500,"t":0}', "robot",
                           ["field 'inputs'", "'a' twice"]),
    "hello input not a string": (b'{"type":"hello","protocol":1,"robot":"r","inputs":[1],"actions":["forward"],'
                                 b'"controls":[],"sample_period_ms":100,"speed":1,"heartbeat_ms":500,"t":0}',
                                 "robot", ["field 'inputs[0]'"]),
    "hello period zero": (b'{"type":"hello","protocol":1,"robot":"r","inputs":["a"],"actions":["forward"],'
                          b'"controls":[],"sample_period_ms":0,"speed":1,"heartbeat_ms":500,"t":0}', "robot",
                          ["field 'sample_period_ms'"]),
    "hello speed zero": (b'{"type":"hello","protocol":1,"robot":"r","inputs":["a"],"actions":["forward"],'
                         b'"controls":[],"sample_period_ms":100,"speed":0,"heartbeat_ms":500,"t":0}', "robot",
                         ["field 'speed'", "above 0"]),
    "hello robot empty": (b'{"type":"hello","protocol":1,"robot":" ","inputs":["a"],"actions":["forward"],'
                          b'"controls":[],"sample_period_ms":100,"speed":1,"heartbeat_ms":500,"t":0}', "robot",
                          ["field 'robot'", "non-empty"]),
    "hello protocol zero": (b'{"type":"hello","protocol":0,"client":"c","scenario":"s"}', "learner",
                            ["field 'protocol'"]),
    "hello client missing": (b'{"type":"hello","protocol":1,"scenario":"s"}', "learner", ["field 'client' missing"]),
    "motor unknown action": (b'{"type":"motor","action":"jump","index":0}', "learner",
                             ["field 'action'", "forward, left, right", "'jump'"]),
    "motor index out of range": (b'{"type":"motor","action":"left","index":3}', "learner", ["field 'index'"]),
    "motor index of another action": (b'{"type":"motor","action":"left","index":2}', "learner",
                                      ["field 'index'", "expected 1"]),
    "motor sharpness above 1": (b'{"type":"motor","action":"left","index":1,"sharpness":1.5}', "learner",
                                ["field 'sharpness'", "from 0 to 1"]),
    "motor sharpness null": (b'{"type":"motor","action":"left","index":1,"sharpness":null}', "learner",
                             ["field 'sharpness'", "null"]),
    "trial negative": (b'{"type":"trial_start","trial":-1}', "learner", ["(trial_start)", "field 'trial'"]),
    "learner heartbeat with t": (b'{"type":"heartbeat","t":1}', "learner", ["unknown field 't'"]),
    "robot heartbeat without t": (b'{"type":"heartbeat"}', "robot", ["field 't' missing"]),
    "error message a number": (b'{"type":"error","message":5}', "robot", ["field 'message'"]),
    "over-long line": (b'{"type":"error","message":"' + b"x" * link.MAX_LINE_BYTES + b'"}', "robot",
                       ["more than 65536"]),
    "control character in the type": (b'{"type":"a\\nb"}', "robot", [r"unknown type 'a\nb'"]),
}  # fmt: skip


@pytest.mark.parametrize("name", BAD)
def test_each_bad_message_is_one_line_naming_it(name):
    line, sender, words = BAD[name]
    with pytest.raises(link.LinkError) as caught:
        link.decode(line, 7, sender)
    text = str(caught.value)
    assert "\n" not in text and text.startswith("message 7"), text
    for word in words:
        assert word in text, (word, text)
    assert len(text) < 400


def test_link_error_is_a_value_error_and_one_the_cli_prints():
    assert issubclass(link.LinkError, ValueError) and issubclass(link.LinkError, NcsError)
    assert issubclass(link.LinkClosed, link.LinkError)


def test_encode_checks_what_it_sends():
    with pytest.raises(link.LinkError, match=r"outgoing message \(sensors\): field 'values\[0\]': expected a finite"):
        link.encode(link.Sensors(1.0, (float("nan"),)))
    with pytest.raises(link.LinkError, match="field 'index'"):
        link.encode(link.Motor("left", 0))
    with pytest.raises(link.LinkError, match="more than the 65536"):
        link.encode(link.RobotHello("r", tuple(f"{k:0200d}" for k in range(400))))
    with pytest.raises(link.LinkError, match="expected a protocol message, got dict"):
        link.encode({"type": "stop"})  # type: ignore[arg-type]


# --------------------------------------------------------------- fuzzing
json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False, allow_infinity=False) | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=12,
)
types = st.sampled_from(["hello", "sensors", "bump", "goal", "ready", "heartbeat", "error", "motor", "stop",
                         "trial_start", "other"])  # fmt: skip
field_names = st.sampled_from(["t", "seq", "values", "protocol", "robot", "inputs", "actions", "controls",
                               "sample_period_ms", "speed", "heartbeat_ms", "client", "scenario", "trial",
                               "action", "index", "sharpness", "message", "x_extra", "other"])  # fmt: skip
messages = st.builds(lambda kind, rest: {"type": kind, **rest}, types,
                     st.dictionaries(field_names, json_values, max_size=10))  # fmt: skip
senders = st.sampled_from(["robot", "learner", None])


@settings(max_examples=400, deadline=None)
@given(st.binary(max_size=300), senders)
def test_decode_raises_only_link_error_on_arbitrary_bytes(data, sender):
    try:
        link.decode(data, 1, sender)
    except link.LinkError as exc:
        assert "\n" not in str(exc)


@settings(max_examples=200, deadline=None)  # (recursive JSON is slow to draw: 200 keep the fast tier fast)
@given(messages, senders)
def test_decode_raises_only_link_error_on_arbitrary_json_objects(obj, sender):
    line = json.dumps(obj).encode()
    try:
        msg = link.decode(line, 1, sender)
    except link.LinkError as exc:
        assert "\n" not in str(exc) and str(exc).startswith("message 1")
        return
    assert link.decode(link.encode(msg), 1, sender) == msg  # what decodes encodes back to itself


@settings(max_examples=300, deadline=None)
@given(st.sampled_from([link.encode(m) for m in FROM_ROBOT + FROM_LEARNER]),
       st.lists(st.tuples(st.integers(min_value=0), st.integers(min_value=0, max_value=255)), min_size=1, max_size=4),
       senders)  # fmt: skip
def test_decode_raises_only_link_error_on_damaged_lines(line, damage, sender):
    data = bytearray(line)
    for at, byte in damage:  # a few bytes overwritten: a robot's own bug, a corrupted buffer
        data[at % len(data)] = byte
    try:
        msg = link.decode(bytes(data), 1, sender)
    except link.LinkError as exc:
        assert "\n" not in str(exc)
        return
    assert link.decode(link.encode(msg), 1, sender) == msg


@settings(max_examples=200, deadline=None)
@given(st.floats(min_value=0, max_value=1e15), st.lists(st.floats(allow_nan=False, allow_infinity=False),
                                                         min_size=1, max_size=8))  # fmt: skip
def test_sensor_readings_round_trip_exactly(t, values):
    msg = link.Sensors(t, tuple(values))
    assert link.decode(link.encode(msg), 1) == msg


# ------------------------------------------------------------- addresses
def test_addresses():
    assert link.parse_address("tcp://127.0.0.1:5555") == ("127.0.0.1", 5555)
    assert link.parse_address("tcp://robot.lab:1") == ("robot.lab", 1)
    assert link.parse_address("tcp://[::1]:65535") == ("::1", 65535)
    assert link.parse_address("tcp://localhost:0", listen=True) == ("localhost", 0)
    assert link.format_address("::1", 80) == "tcp://[::1]:80" and link.format_address("h", 1) == "tcp://h:1"


@pytest.mark.parametrize("address, listen_too, words", [
    ("127.0.0.1:5555", False, "expected tcp://HOST:PORT"),
    ("udp://h:1", False, "expected tcp://HOST:PORT"),
    ("tcp://h", False, "expected tcp://HOST:PORT"),
    ("tcp://:5", False, "expected tcp://HOST:PORT"),
    ("tcp://a:b:5", False, "expected tcp://HOST:PORT"),
    ("tcp://[zz]:5", False, "IPv6 host in brackets"),
    ("tcp://h:0", False, "from 1 to 65535"),
    ("tcp://h:65536", True, "from 0 to 65535"),
    ("tcp://h:-1", True, "whole number"),
    ("tcp://h:٣", True, "whole number"),
    ("tcp://h p:5", False, "expected tcp://HOST:PORT"),
])  # fmt: skip
def test_bad_addresses(address, listen_too, words):
    with pytest.raises(link.LinkError) as caught:
        link.parse_address(address, listen=listen_too)
    assert words in str(caught.value) and "\n" not in str(caught.value)


# --------------------------------------------------------- the transport
@pytest.fixture
def pair():
    """(learner's connection, robot's connection) on loopback."""
    with link.listen("tcp://127.0.0.1:0") as listener:
        assert listener.address.startswith("tcp://127.0.0.1:") and not listener.address.endswith(":0")
        learner = link.connect(listener.address, timeout=5.0)
        robot = listener.accept(timeout=5.0)
        assert robot is not None
    yield learner, robot
    learner.close()
    robot.close()


def test_a_connection_carries_messages_both_ways(pair):
    learner, robot = pair
    learner.send(link.Hello("ncs-des test", "s"))
    assert robot.recv(5.0) == link.Hello("ncs-des test", "s")
    robot.send(ROBOT_HELLO)
    robot.send(link.Sensors(0.0, (1.0, 2.0, 3.0)))
    assert learner.recv(5.0) == ROBOT_HELLO
    assert learner.recv(5.0) == link.Sensors(0.0, (1.0, 2.0, 3.0))
    assert learner.recv(0.05) is None  # nothing more: None after the timeout
    assert (learner.received, robot.sent, robot.received, learner.sent) == (2, 2, 1, 1)


def test_lines_split_across_reads_and_many_in_one_read(pair):
    learner, robot = pair
    robot.send_line(b'{"type":"bump",')
    assert learner.recv(0.05) is None  # half a line: nothing yet
    robot.send_line(b'"seq":1,"t":5}\n{"type":"ready","seq":2,"t":6}\n{"type":"heartbeat","t":7}\n')
    assert learner.recv(5.0) == link.Bump(1, 5.0)
    assert learner.pending()
    assert learner.recv(0) == link.Ready(2, 6.0)
    assert learner.recv(0) == link.Heartbeat(7.0)


def test_a_bad_message_names_the_address_and_its_number(pair):
    learner, robot = pair
    robot.send(link.Heartbeat(1.0))
    robot.send_line(b'{"type":"sensors","t":2,"values":["x"]}\n')
    assert learner.recv(5.0) == link.Heartbeat(1.0)
    with pytest.raises(link.LinkError) as caught:
        learner.recv(5.0)
    assert str(caught.value) == (f"{learner.address}: message 2 (sensors): field 'values[0]': expected a finite "
                                 "number, got the string 'x'")  # fmt: skip


def test_an_over_long_line_is_refused_without_waiting_for_its_end(pair):
    learner, robot = pair
    sender = threading.Thread(target=lambda: robot.send_line(b"x" * (link.MAX_LINE_BYTES + 10)))
    sender.start()
    with pytest.raises(link.LinkError, match=r"message 1: a line longer than 65536 bytes"):
        learner.recv(5.0)
    sender.join(5.0)


def test_a_closed_peer_is_link_closed(pair):
    learner, robot = pair
    robot.send(link.Heartbeat(3.0))
    robot.close()
    assert learner.recv(5.0) == link.Heartbeat(3.0)  # what came before the close is still read
    with pytest.raises(link.LinkClosed, match=r"the robot closed the connection after 1 messages"):
        learner.recv(5.0)
    with pytest.raises(link.LinkClosed, match="the connection is closed"):
        robot.send(link.Stop())


def test_connecting_to_nobody_is_one_line():
    with socket.socket() as s:  # a free port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(link.LinkError) as caught:
        link.connect(f"tcp://127.0.0.1:{port}", timeout=2.0)
    assert str(caught.value).startswith(f"tcp://127.0.0.1:{port}: could not connect to the robot")


def test_listening_on_a_taken_port_is_one_line():
    with link.listen("tcp://127.0.0.1:0") as first:
        with pytest.raises(link.LinkError, match="cannot listen there"):
            link.listen(first.address)
        assert first.accept(timeout=0.01) is None  # nobody came
