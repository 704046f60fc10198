"""The robot link's transport: JSON lines over TCP (docs/robot.md).

* :func:`parse_address` reads ``tcp://HOST:PORT`` (an IPv6 host in brackets);
* :func:`connect` is the learner's side: it connects to the robot;
* :func:`listen` is the robot's side: a :class:`Listener` that accepts learners;
* a :class:`Connection` sends messages (:meth:`~Connection.send`, thread-safe) and
  receives them (:meth:`~Connection.recv`, with a timeout: None when nothing came),
  each decoded strictly (:func:`.protocol.decode`) and numbered from 1.

Every failure is a :class:`~.protocol.LinkError` (a closed or broken connection a
:class:`~.protocol.LinkClosed`) whose one line starts with the address.
"""

from __future__ import annotations

import contextlib
import socket
import threading
import time

from .protocol import MAX_LINE_BYTES, LinkClosed, LinkError, Message, Sender, decode, encode

SCHEME = "tcp://"
#: bytes asked of the socket per read
READ_BYTES = 65536


def parse_address(address: str, listen: bool = False) -> tuple[str, int]:
    """``(host, port)`` of ``"tcp://HOST:PORT"``; port 0 (any free port) only
    when ``listen``.  ``LinkError`` naming the address and what was expected."""
    expected = f"expected {SCHEME}HOST:PORT (e.g. {SCHEME}127.0.0.1:5555)"
    if not isinstance(address, str):
        raise LinkError(f"address: {expected}, got {type(address).__name__}")
    shown = address if len(address) <= 200 else address[:200] + "..."
    if not address.startswith(SCHEME):
        raise LinkError(f"address '{shown}': {expected}")
    rest = address[len(SCHEME):]
    host, sep, port_text = rest.rpartition(":")
    if host.startswith("["):  # an IPv6 address: tcp://[::1]:5555
        host = host[1:-1] if host.endswith("]") else ""
        if not host or any(c not in "0123456789abcdefABCDEF:." for c in host):
            raise LinkError(f"address '{shown}': {expected}, an IPv6 host in brackets")
    elif not sep or not host or any(c.isspace() or c in "/[]@?#:" or not c.isprintable() for c in host):
        raise LinkError(f"address '{shown}': {expected}")
    if not port_text.isascii() or not port_text.isdigit() or len(port_text) > 5:
        raise LinkError(f"address '{shown}': the port must be a whole number from {0 if listen else 1} to 65535")
    port = int(port_text)
    if not (0 if listen else 1) <= port <= 65535:
        raise LinkError(f"address '{shown}': the port must be a whole number from {0 if listen else 1} to 65535")
    return host, port


def format_address(host: str, port: int) -> str:
    """``tcp://HOST:PORT`` (an IPv6 host in brackets)."""
    return f"{SCHEME}[{host}]:{port}" if ":" in host else f"{SCHEME}{host}:{port}"


class Connection:
    """One JSON-lines connection.  ``peer``: who is at the other end (``"robot"``
    on the learner's side, ``"learner"`` on the robot's): the messages received
    are decoded as that side's.  ``address``: the peer's ``tcp://`` address, the
    start of every error.  ``received``, ``sent``: messages so far."""

    def __init__(self, sock: socket.socket, peer: Sender, address: str):
        self.sock, self.peer, self.address = sock, peer, address
        self.received = 0
        self.sent = 0
        self._buffer = bytearray()
        self._send_lock = threading.Lock()
        self._closed = False

    def __enter__(self) -> Connection:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def fileno(self) -> int:
        return self.sock.fileno()

    @property
    def closed(self) -> bool:
        return self._closed

    def send(self, msg: Message) -> None:
        """Send ``msg`` (checked as :func:`.protocol.encode` checks it); ``LinkClosed`` if the connection broke."""
        self.send_line(encode(msg))

    def send_line(self, line: bytes) -> None:
        """Send bytes as they are (a line already encoded; tests send malformed ones so)."""
        with self._send_lock:
            if self._closed:
                raise LinkClosed(f"{self.address}: the connection is closed")
            try:
                self.sock.sendall(line)
            except OSError as exc:
                raise LinkClosed(f"{self.address}: the connection broke while sending ({_reason(exc)})") from None
            self.sent += 1

    def pending(self) -> bool:
        """Whether a whole line is already buffered (``recv(0)`` returns it without reading)."""
        return b"\n" in self._buffer

    def recv_line(self, timeout: float | None) -> bytes | None:
        """The next line's bytes (its newline dropped), or None when none came within
        ``timeout`` seconds (None: wait as long as it takes).  ``LinkError`` on a line
        over :data:`~.protocol.MAX_LINE_BYTES`; ``LinkClosed`` when the peer closed."""
        deadline = None if timeout is None else time.monotonic() + max(0.0, timeout)
        while True:
            end = self._buffer.find(b"\n")
            if end >= 0:
                if end + 1 > MAX_LINE_BYTES:
                    raise self._too_long()
                line = bytes(self._buffer[:end])
                del self._buffer[: end + 1]
                self.received += 1
                return line
            if len(self._buffer) >= MAX_LINE_BYTES:
                raise self._too_long()
            if self._closed:
                raise LinkClosed(f"{self.address}: the connection is closed")
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                return None
            try:
                self.sock.settimeout(left if left is None else max(left, 1e-6))
                chunk = self.sock.recv(READ_BYTES)
            except TimeoutError:
                return None
            except OSError as exc:
                raise LinkClosed(f"{self.address}: the connection broke ({_reason(exc)}) after "
                                 f"{self.received} messages") from None  # fmt: skip
            if not chunk:
                tail = " (in the middle of a line)" if self._buffer else ""
                raise LinkClosed(f"{self.address}: the {self.peer} closed the connection after "
                                 f"{self.received} messages{tail}")  # fmt: skip
            self._buffer += chunk

    def _too_long(self) -> LinkError:
        return LinkError(f"{self.address}: message {self.received + 1}: a line longer than {MAX_LINE_BYTES} bytes "
                         "(expected one JSON object per line)")  # fmt: skip

    def recv(self, timeout: float | None) -> Message | None:
        """The next message, decoded as the peer's, or None when none came within
        ``timeout`` seconds.  ``LinkError`` (address, message number, field) on an
        out-of-spec message; ``LinkClosed`` when the peer closed."""
        line = self.recv_line(timeout)
        if line is None:
            return None
        try:
            return decode(line, self.received, self.peer)
        except LinkError as exc:
            raise LinkError(f"{self.address}: {exc}") from None

    def close(self) -> None:
        """Close the socket (again: nothing)."""
        with self._send_lock:
            if self._closed:
                return
            self._closed = True
        with contextlib.suppress(OSError):  # not connected any more
            self.sock.shutdown(socket.SHUT_RDWR)
        self.sock.close()


def _reason(exc: OSError) -> str:
    return exc.strerror or type(exc).__name__


def connect(address: str, timeout: float) -> Connection:
    """The learner's connection to the robot at ``address`` (``tcp://HOST:PORT``),
    refused with one line if it is not made within ``timeout`` seconds."""
    host, port = parse_address(address)
    try:
        sock = socket.create_connection((host, port), timeout=timeout)
    except TimeoutError:
        raise LinkError(f"{address}: no robot answered within {timeout:g} s (is it running and listening there?)"
                        ) from None  # fmt: skip
    except OSError as exc:
        raise LinkError(f"{address}: could not connect to the robot ({_reason(exc)}; is it running and "
                        "listening there?)") from None  # fmt: skip
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return Connection(sock, "robot", address)


class Listener:
    """The robot's listening socket.  ``address``: its ``tcp://HOST:PORT``, with the
    real port when the one asked for was 0."""

    def __init__(self, sock: socket.socket, host: str):
        self.sock = sock
        self.address = format_address(host, sock.getsockname()[1])

    def __enter__(self) -> Listener:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def fileno(self) -> int:
        return self.sock.fileno()

    def accept(self, timeout: float | None) -> Connection | None:
        """The next learner's connection, or None if none came within ``timeout`` seconds."""
        self.sock.settimeout(timeout)
        try:
            sock, peer = self.sock.accept()
        except TimeoutError:
            return None
        except OSError as exc:
            raise LinkError(f"{self.address}: could not accept a connection ({_reason(exc)})") from None
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        sock.settimeout(None)
        return Connection(sock, "learner", format_address(peer[0], peer[1]))

    def close(self) -> None:
        self.sock.close()


def listen(address: str, backlog: int = 8) -> Listener:
    """A :class:`Listener` on ``address`` (``tcp://HOST:PORT``; port 0: a free one)."""
    host, port = parse_address(address, listen=True)
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
        family, kind, proto, _, where = infos[0]
        sock = socket.socket(family, kind, proto)
    except OSError as exc:
        raise LinkError(f"{address}: cannot listen there ({_reason(exc)})") from None
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(where)
        sock.listen(backlog)
    except OSError as exc:
        sock.close()
        raise LinkError(f"{address}: cannot listen there ({_reason(exc)})") from None
    return Listener(sock, host)
