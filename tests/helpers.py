"""Helpers shared by the tests."""

import re
import subprocess
import sys


def cli(cwd, *args, timeout=180):
    """Run ``python -m ncs_des.cli ARGS`` in ``cwd``; return the completed process."""
    return subprocess.run(
        [sys.executable, "-m", "ncs_des", *map(str, args)],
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


def assert_usage_error(proc):
    """A refused command: exit 2, one ``ncs-des: error:`` line, no traceback, no stdout."""
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("ncs-des: error: "), proc.stderr
    assert proc.stdout == "", proc.stdout
    return lines[0]


def make(cls, **params):
    """A plugin instance as a run makes it: ``cls(cls.Params(**params))``, or ``cls()``."""
    return cls(cls.Params(**params)) if cls.Params is not None else cls()
