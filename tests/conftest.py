"""Shared helpers: build a seeded Woods1 learner from a scenario dict."""

from __future__ import annotations

from pathlib import Path

import pytest

from ncs_des.config.loading import Loaded
from ncs_des.config.scenario import validate_scenario
from ncs_des.runs.build import build_run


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


@pytest.fixture
def build():
    """``build(learner={...}, run={...}, params={...}, observers=[...]) -> (world, pm, learner)``."""

    def _build(learner=None, run=None, world=None, changes=(), observers=(), params=None):
        return build_run(make_loaded(learner, run, world, changes, params), 0, observers)

    return _build
