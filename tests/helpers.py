"""Helpers shared by the CLI and history tests."""

import re
import subprocess
import sys


def cli(cwd, *args, timeout=180):
    """Run ``python -m ncs_des.cli ARGS`` in ``cwd``; return the completed process."""
    return subprocess.run(
        [sys.executable, "-m", "ncs_des.cli", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=timeout,
    )


def substitute(text, pattern, repl):
    """Replace the one line matching ``pattern``; fail if the template changed."""
    new, n = re.subn(pattern, repl, text, count=1, flags=re.M)
    assert n == 1, f"scenario template changed: {pattern!r} not found"
    return new
