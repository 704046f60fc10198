"""A world kind from a package: a corridor of cells with food at one end.

Input: the animat's cell, one-hot.  Actions: 0 west, 1 east.  A trial starts
on a uniformly random cell that is not the food; stepping onto the food pays
``reward`` and ends it.  The change kind ``flip_food`` moves the food to the
other end.
"""

from typing import Literal

import numpy as np
from pydantic import Field

from ncs_des.kernel import Cause, Outcome
from ncs_des.worlds import ChangeBase, World, WorldConfig


class CorridorConfig(WorldConfig):
    kind: Literal["corridor"]
    length: int = Field(6, ge=2, le=64, description="cells in the corridor")
    reward: float = Field(1000.0, description="reward for stepping onto the food")


class FlipFood(ChangeBase):
    """Move the food to the other end of the corridor."""

    kind: Literal["flip_food"]


class Corridor(World):
    kind = "corridor"
    Config = CorridorConfig
    changes = (FlipFood,)
    n_actions = 2
    default_cache = 64

    def __init__(self, length: int, reward: float, rng):
        self.n_inputs = length
        self.reward = float(reward)
        self.rng = rng
        self.food = length - 1
        self.pos = 0
        self._inputs = np.eye(length)
        self._inputs.setflags(write=False)

    @classmethod
    def from_config(cls, cfg, base_dir, rng=None):
        return cls(cfg.length, cfg.reward, rng if rng is not None else np.random.default_rng())

    def save_state(self):
        # what a corridor built afresh does not have: its random stream, and where the food is now
        return {"rng": self.rng.bit_generator.state, "food": self.food}

    def load_state(self, state):
        if state["food"] not in (0, self.n_inputs - 1):
            raise ValueError(f"food: expected 0 or {self.n_inputs - 1}")
        self.food = state["food"]
        self.rng.bit_generator.state = state["rng"]

    def reset(self):
        start = int(self.rng.integers(self.n_inputs - 1))
        self.pos = start if start < self.food else start + 1
        return self._inputs[self.pos]

    def observe(self):
        return self._inputs[self.pos]

    def perform(self, env, action):
        self.pos = min(max(self.pos + (1 if action == 1 else -1), 0), self.n_inputs - 1)
        if self.pos == self.food:
            return env.timeout(1, Outcome(self.reward, True, 1, Cause.GOAL))
        return env.timeout(1, Outcome(0.0, False, 1, Cause.ACTION_END))

    def apply_change(self, change):
        self.food = self.n_inputs - 1 - self.food

    def optimum(self):
        distances = [abs(c - self.food) for c in range(self.n_inputs) if c != self.food]
        return {"optimal_steps": float(np.mean(distances))}
