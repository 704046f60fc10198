"""A ``sweep --dask ADDRESS``, checked before the study is read: the form of a
scheduler's address (``[SCHEME://]HOST:PORT``), without importing Dask or
connecting (whether a scheduler answers there is found when the sweep starts)."""

from __future__ import annotations

import re

from ..errors import NcsError

#: the schemes of Dask's network transports
SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")
_HOST = re.compile(r"^(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+)$")


def check_address(address: str) -> None:
    """Refuse (:class:`NcsError`, one line) an address that is not ``[SCHEME://]HOST:PORT``
    with a scheme of :data:`SCHEMES` and a port from 1 to 65535."""
    expected = f"--dask {address!r}: expected a scheduler address [SCHEME://]HOST:PORT, e.g. tcp://127.0.0.1:8786"
    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    if scheme not in SCHEMES:
        raise NcsError(f"{expected} (the scheme is one of {', '.join(SCHEMES)}, not {scheme!r})")
    host, colon, port = rest.rpartition(":")
    if not colon or not _HOST.match(host):
        raise NcsError(f"{expected} (no host and port)")
    if not port.isdigit() or not 1 <= int(port) <= 65535:
        raise NcsError(f"{expected} (the port is a number from 1 to 65535, not {port!r})")
