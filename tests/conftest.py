"""Shared helpers: build a seeded Woods1 learner from a scenario dict."""

from __future__ import annotations

from pathlib import Path

import pytest

from ncs_des.config.loading import Loaded
from ncs_des.config.scenario import validate_scenario
from ncs_des.runs.build import build_run

from helpers import launches_slow_work


def make_loaded(learner=None, run=None, world=None, changes=(), params=None, record=None):
    """A :class:`Loaded` Woods1 scenario with small defaults, overridable per key."""
    data = {
        "world": {"kind": "grid", "map": "woods1", **(world or {})},
        "learner": {"population": 10, **(learner or {})},
        "run": {"trials": 3, "exploit_trials": 0, "runs": 1, "seed": 7, "max_steps_per_trial": 50, **(run or {})},
        "record": dict(record or {}),
        "changes": list(changes),
        "params": dict(params or {}),
    }
    return Loaded(validate_scenario(data), Path("t.toml"), "", [])


def pytest_configure(config):
    """On a machine whose compiled kernels are not cached yet (a fresh clone: CI), compile them once
    here, in the controlling process, before the workers and their subprocesses start: else each
    would compile the same kernels at the same time (about 22 CPU-seconds each)."""
    cache = Path(__file__).resolve().parents[1] / "ncs_des" / "compiled" / "__pycache__"
    if hasattr(config, "workerinput") or any(cache.glob("moves.moves-*.nbi")):
        return
    from ncs_des.runs.build import execute

    for learner in ({}, {"plugins": {"constructivism": "self_adaptive_constructivism"}},
                    {"plugins": {"select_action": "xcs_prediction_array", "reinforce": "xcs_reinforcement",
                                 "discover": "xcs_ga", "delete": "xcs_deletion"}}):  # fmt: skip
        execute(make_loaded({"population": 20, **learner}, {"trials": 5}), 0, [])


@pytest.fixture
def build():
    """``build(learner={...}, run={...}, params={...}, observers=[...]) -> (world, pm, learner)``."""

    def _build(learner=None, run=None, world=None, changes=(), observers=(), params=None):
        return build_run(make_loaded(learner, run, world, changes, params), 0, observers)

    return _build


@pytest.fixture
def ticker(monkeypatch):
    """World kind ``ticker`` (:mod:`timed_world`, a timed world that takes timed changes) as a built-in,
    for the length of a test, in this process only (so a run of it runs with one job)."""
    from ncs_des.worlds import registry

    monkeypatch.setitem(registry.BUILTIN_KINDS, "ticker", "timed_world:TickerWorld")
    from timed_world import TickerWorld

    return TickerWorld


@pytest.fixture(autouse=True, scope="session")
def _no_fsync():
    """In the test processes, ``os.fsync`` returns at once: the files of a history are still written,
    closed and renamed into place as they are (a process killed at any moment, which the slow tests'
    subprocesses are, leaves what it leaves with or without it), but not forced to the disk, which
    only a power cut could tell and which costs milliseconds a file on a busy machine."""
    import os

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(os, "fsync", lambda fd: None)
        yield


# ------------------------------------------------------------- the test tiers
@pytest.hookimpl(wrapper=True)
def pytest_runtest_setup(item):
    with _tier_guard(item):
        return (yield)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item):
    with _tier_guard(item):
        return (yield)


class SlowWorkInFastTest(AssertionError):
    """A test not marked ``slow`` started what only a slow test may."""


def _tier_guard(item):
    """While a test not marked ``slow`` is set up or called (its module
    fixtures included), starting a process :func:`launches_slow_work` names
    fails it: mark it ``@pytest.mark.slow`` (or the module, ``pytestmark``)."""
    import contextlib
    import subprocess

    if item.get_closest_marker("slow") is not None:
        return contextlib.nullcontext()

    @contextlib.contextmanager
    def guard():
        original = subprocess.Popen._execute_child

        def refuse(self, args, *rest, **kwargs):
            what = launches_slow_work(args)
            if what is not None:
                raise SlowWorkInFastTest(f"{item.nodeid} starts {what} ({args!r}) but is not marked slow")
            return original(self, args, *rest, **kwargs)

        subprocess.Popen._execute_child = refuse
        try:
            yield
        finally:
            subprocess.Popen._execute_child = original

    return guard()
