"""A replicate in a process of its own: ``python -m ncs_des.runs.worker SPEC``.

:func:`ncs_des.runs.runner.run_scenario` starts one per replicate with
``jobs > 1`` (a fresh interpreter: nothing is forked with a file open).
``SPEC`` is JSON: the scenario path and ``--set`` values, the replicate, the
partial folder, whether to report progress.  The worker runs the scenario the
partial folder's root records (its resolved scenario), not the file at the
path: a file edited while a sweep runs changes none of its replicates.

The worker talks to its parent on stdout, one line a message (``progress
N``, ``error MESSAGE``, ``failed MESSAGE``), and exits 0 when its run
completed, 3 when it stopped at a checkpoint, 2 on an error the user can fix,
1 on any other exception (one line; with ``NCS_DES_DEBUG=1`` its traceback on
stderr instead).

Signals: SIGINT is the parent's to answer: the worker runs in a process group
of its own, so a Ctrl-C at the terminal reaches only the parent (even while the
worker's interpreter starts, before any handler of its own), and the worker
ignores SIGINT anyway; SIGUSR1 (from the parent) and SIGTERM (from the parent's owner, e.g.
a batch scheduler) stop the run at its next trial boundary, after a
checkpoint; a second SIGTERM stops it at once.  The handlers are in place
before anything heavy is imported.

A worker never outlives its parent (``spec["parent"]``), which holds the
output's lock: were it to go on writing after its parent was killed, a
``--resume`` would write the same run beside it.  On Linux the kernel kills
it with its parent (``PR_SET_PDEATHSIG``); elsewhere it stops at its next
trial boundary.
"""

import os
import signal
import sys

EXIT_STOPPED = 3
STOP_SIGNAL = signal.SIGUSR1
_stops: list[int] = []


def _on_stop(signum, frame):
    _stops.append(signum)
    if _stops.count(signal.SIGTERM) > 1:
        os._exit(128 + signum)


def _install(parent: int) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _on_stop)
    signal.signal(STOP_SIGNAL, _on_stop)
    if sys.platform.startswith("linux"):
        import ctypes

        PR_SET_PDEATHSIG = 1
        ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent:  # the parent died before the line above
        os._exit(128 + signal.SIGKILL)


def _orphaned(parent: int) -> bool:
    return os.getppid() != parent


def _say(kind: str, value) -> None:
    import json

    print(f"{kind} {json.dumps(value)}", flush=True)


def _point(value):
    """The study point of the spec (``[number, name, [[key, value], ...]]`` or None), checked."""
    from ..plugins.context import StudyPoint

    if value is None:
        return None
    number, name, settings = value
    if not (isinstance(number, int) and isinstance(name, str)
            and all(isinstance(k, str) and isinstance(v, str) for k, v in settings)):
        raise ValueError(f"spec point: expected [int, str, [[str, str], ...]], got {value!r}")
    return StudyPoint(number, name, tuple((k, v) for k, v in settings))


def _tuning(value):
    """The spec's tuning report (:class:`~ncs_des.plugins.context.TrialReport` as a list, or None), checked."""
    from ..plugins.context import TrialReport

    return None if value is None else TrialReport.from_list(value)


def main(spec: dict) -> int:
    from pathlib import Path

    from ..config.loading import as_recorded
    from ..errors import NcsError, one_line
    from ..history.assemble import root_scenario
    from .keeper import record_run

    report = (lambda n: _say("progress", n)) if spec["report"] else None
    try:
        text, resolved = root_scenario(spec["partial"])  # what the history records, not the file as it is now
        loaded = as_recorded(resolved, spec["scenario"], text, spec["overrides"])
        done = record_run(loaded, spec["index"], Path(spec["partial"]), report,
                          lambda: bool(_stops) or _orphaned(spec["parent"]), _point(spec.get("point")),
                          tuning=_tuning(spec.get("tuning")))
    except NcsError as exc:
        _say("error", str(exc))  # the parent names the run (Task.failed)
        return 2
    except Exception as exc:
        if os.environ.get("NCS_DES_DEBUG"):
            raise  # the traceback goes to the inherited stderr
        _say("failed", one_line(exc))
        return 1
    return 0 if done else EXIT_STOPPED


if __name__ == "__main__":
    import json

    from .signals import pause_at

    _spec = json.loads(sys.argv[1])
    pause_at("worker")  # test-only (ncs_des.runs.signals): a worker caught as it starts
    _install(_spec["parent"])
    sys.exit(main(_spec))
