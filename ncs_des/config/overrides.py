"""``--set KEY=VALUE``: a scenario key by its dotted path, a value in TOML syntax."""

from __future__ import annotations

import math
import tomllib


def parse_value(text: str):
    """A ``--set`` value: TOML syntax if it parses (``3000``, ``true``,
    ``[0, 0.01]``, ``"x"``), else the plain string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except (tomllib.TOMLDecodeError, ValueError, RecursionError):  # also: a 5,000-digit number, [[[[...]]]]
        return text


def _basic_string(text: str) -> str:
    """``text`` as a TOML basic string: quotes, backslashes and control characters escaped."""
    escaped = "".join(
        "\\" + c if c in '"\\' else f"\\u{ord(c):04x}" if ord(c) < 0x20 or ord(c) == 0x7F else c for c in text
    )
    return f'"{escaped}"'


def format_value(value) -> str:
    """``value`` in the TOML syntax :func:`parse_value` reads back to it
    (``3000``, ``0.05``, ``inf``, ``true``, ``"x"``, ``[-1.0, 1.0]``, ``{a = 1}``)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        return ("inf" if value > 0 else "-inf") if math.isinf(value) else repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return _basic_string(value)
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_basic_string(str(k))} = {format_value(v)}" for k, v in value.items()) + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    raise TypeError(f"not a TOML value: {value!r}")


def _index(part: str, items: list) -> int:
    """A list item's index: a whole number naming an item (no ``-1``)."""
    if not part.isdigit() or int(part) >= len(items):
        raise IndexError(part)
    return int(part)


def apply_override(data: dict, key: str, value) -> None:
    """Set dotted ``key`` in nested ``data``; list items by index (``changes.0.at_trial``)."""
    parts = key.split(".")
    node = data
    for i, part in enumerate(parts[:-1]):
        nxt = parts[i + 1]
        if isinstance(node, list):
            node = node[_index(part, node)]
            continue
        if part not in node or not isinstance(node[part], (dict, list)):
            node[part] = [] if nxt.lstrip("-").isdigit() else {}
        node = node[part]
    last = parts[-1]
    if isinstance(node, list):
        node[_index(last, node)] = value
    else:
        node[last] = value
