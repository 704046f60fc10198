"""A small timed world that takes changes at simulated times, for the tests of ``[[changes]] at_time``.

The ticker: action 1 moves a counter on at ``level`` a tick, action 0 holds it; the goal is at
``goal``.  A trial starts the counter at ``start`` (or, by default, at a draw of 0..99 from the
world's stream); the goal's turnaround takes ``turn_ms`` and belongs to no trial.  Its one change
kind, ``set_level``, changes the rate from the tick it applies at: so a change that comes mid-action
moves the goal, which the world predicts again at the kernel's next ``act``, as the events arena does
with its contacts.  One tick is a millisecond.  The inputs are the level and the counter's share of
the way to the goal.  The ``ticker`` fixture (conftest.py) makes it a world kind.  ``applied``
logs each change as ``(tick, level)``; ``acts`` each stretch as ``(tick, ticks, action, controls)``
(neither is state).
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field

from ncs_des.kernel.changes import ChangeBase
from ncs_des.kernel.outcomes import Cause, Outcome
from ncs_des.kernel.world import TimedWorld, WorldConfig


class TickerConfig(WorldConfig):
    kind: Literal["ticker"] = "ticker"
    sample_ms: int = Field(100, ge=1)
    max_action_ms: int = Field(500, ge=1)
    max_trial_ms: int = Field(3000, ge=1)
    step_ms: int = Field(1, ge=1)
    goal: int = Field(600, ge=1)
    start: int | None = Field(None, ge=0)
    turn_ms: int = Field(40, ge=0)
    controls: int = Field(0, ge=0, le=1)
    timed: bool = True  # takes timed changes


class SetLevel(ChangeBase):
    kind: Literal["set_level"]
    level: int = Field(ge=0, le=4)


class TickerWorld(TimedWorld[TickerConfig]):
    kind = "ticker"
    Config = TickerConfig
    changes = (SetLevel,)
    tick_seconds = 0.001
    n_inputs = 2
    n_actions = 2

    def __init__(self, cfg: TickerConfig | None = None, rng=None):
        cfg = cfg if cfg is not None else TickerConfig()
        self.cfg = cfg
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.sample_ticks, self.max_action_ticks = cfg.sample_ms, cfg.max_action_ms
        self.max_trial_ticks = cfg.max_trial_ms
        self.step_ticks = cfg.step_ms
        self.controls = cfg.controls
        self.level, self.progress = 1, 0
        self.env = None
        self.running: tuple[int, int] | None = None  # (tick, action) of the stretch running
        self.applied: list[tuple[int, int]] = []
        self.acts: list[tuple] = []

    @classmethod
    def from_config(cls, cfg, base_dir, rng):
        return cls(cfg, rng)

    @classmethod
    def takes_timed_changes(cls, cfg) -> bool:
        return cfg.timed

    def save_state(self) -> dict:
        return {"rng": self.rng.bit_generator.state, "level": self.level}

    def load_state(self, state: dict) -> None:
        self.rng.bit_generator.state = state["rng"]
        self.level = int(state["level"])

    def _settle(self) -> None:
        """The counter moved on to now by the stretch running."""
        if self.running is not None and self.env is not None:
            since, action = self.running
            self.progress += (self.env.now - since) * (self.level if action == 1 else 0)
            self.running = (self.env.now, action)

    def reset(self):
        self.running = None
        self.progress = self.cfg.start if self.cfg.start is not None else int(self.rng.integers(0, 100))
        return self.observe()

    def observe(self):
        self._settle()
        return np.array([float(self.level), min(self.progress / self.cfg.goal, 1.0)])

    def act(self, env, action, ticks, controls=None):
        self.env = env
        self._settle()
        self.running = (env.now, action)
        self.acts.append((env.now, ticks, action, controls))
        rate = self.level if action == 1 else 0
        if rate == 0:
            return None
        due = math.ceil((self.cfg.goal - self.progress) / rate)
        if due > ticks:
            return None
        return env.timeout(due, value=Outcome(1000.0, True, due, Cause.GOAL))

    def reflex(self, env, outcome):
        self._settle()
        self.running = None
        return env.timeout(self.cfg.turn_ms, value=0)

    def apply_change(self, change) -> None:
        self._settle()
        self.level = change.level
        self.applied.append((self.env.now if self.env is not None else -1, change.level))


#: a scenario of the ticker for a learner (T-NCS, as the arena's), ``{changes}`` for its [[changes]]
SCENARIO = """\
[world]
kind = "ticker"
max_trial_ms = 3000
[learner]
population = 40
hidden = 1
hidden_max = 2
[learner.plugins]
representation = "rbf"
match = "any_positive"
cover = "centred_random"
continuation = "tncs"
reinforce = "tncs_semi_markov"
discover = "tncs_trial_end_ga"
[params.rbf]
centre_init = [0.0, 1.0]
[run]
trials = 12
exploit_trials = 0
runs = 2
seed = 5
[record]
snapshot_every = 4
flush_every = 3
checkpoint_every = 4
{changes}"""
