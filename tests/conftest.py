"""Shared helpers: build a seeded Woods1 learner from a scenario dict."""

from __future__ import annotations

from pathlib import Path

import pytest

from ncs_des.runner import build_run
from ncs_des.scenario import Loaded, Scenario


def make_loaded(learner=None, run=None, world=None, changes=()):
    """A :class:`Loaded` Woods1 scenario with small defaults, overridable per key."""
    data = {
        "world": {"kind": "grid", "map": "woods1", **(world or {})},
        "learner": {"population": 10, **(learner or {})},
        "run": {"trials": 3, "exploit_trials": 0, "runs": 1, "seed": 7, "max_steps_per_trial": 50, **(run or {})},
        "changes": list(changes),
    }
    return Loaded(Scenario.model_validate(data), Path("t.toml"), "", [])


@pytest.fixture
def build():
    """``build(learner={...}, run={...}, observers=[...]) -> (world, pm, learner)``."""

    def _build(learner=None, run=None, world=None, changes=(), observers=()):
        return build_run(make_loaded(learner, run, world, changes), 0, observers)

    return _build
