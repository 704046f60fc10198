"""Validation errors as one line: ``SOURCE: dotted.key: what was expected (got value)``."""

from __future__ import annotations

from pydantic import ValidationError

#: error types whose message already says everything (no "(got ...)")
OWN_MESSAGES = ("missing", "extra_forbidden", "invalid", "plugin")


def format_validation(err: ValidationError, source: str) -> str:
    """The first error of ``err`` as one line, with a count of the others."""
    e = err.errors(include_url=False)[0]
    msg = e["msg"].removeprefix("Value error, ")
    if e["type"] == "extra_forbidden" and not msg.startswith("unknown key"):
        msg = "unknown key"
    got = ""
    if e["type"] not in OWN_MESSAGES and "input" in e and not isinstance(e["input"], dict):
        got = f" (got {e['input']!r})"
    more = len(err.errors()) - 1
    tail = f" [and {more} more error{'s' if more > 1 else ''}]" if more else ""
    key = ".".join(str(p) for p in e["loc"])
    return f"{source}: {key + ': ' if key else ''}{msg}{got}{tail}"
