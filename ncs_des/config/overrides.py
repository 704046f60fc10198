"""``--set KEY=VALUE``: a scenario key by its dotted path, a value in TOML syntax."""

from __future__ import annotations

import tomllib


def parse_value(text: str):
    """A ``--set`` value: TOML syntax if it parses (``3000``, ``true``,
    ``[0, 0.01]``, ``"x"``), else the plain string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except (tomllib.TOMLDecodeError, ValueError, RecursionError):  # also: a 5,000-digit number, [[[[...]]]]
        return text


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
