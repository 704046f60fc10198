"""A grid maze (Woods1, or any text map) as a Gymnasium environment."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..worlds.grid import GridConfig, GridWorld
from ..worlds.grid.maps import BLANK, FOOD, TREE
from . import MAZE_MAX_STEPS

#: RGB of each cell kind in ``render()``, and of the animat
COLOURS = {BLANK: (255, 255, 255), TREE: (34, 120, 50), FOOD: (230, 160, 20)}
ANIMAT = (40, 70, 200)
CELL_PIXELS = 16


class MazeEnv(gym.Env):
    """The grid world of :mod:`ncs_des.worlds.grid` with Gymnasium's surface.

    * observation: the 16 sensor bits (``MultiBinary(16)``: N, NE, ... NW, two
      bits each; blank 00, tree 10, food 11);
    * action: one of the eight moves (``Discrete(8)``, N first, clockwise);
    * reward: ``reward`` for stepping onto food, else 0;
    * ``terminated`` on food; ``truncated`` after ``max_steps`` moves without it
      (the kernel's ``max_steps_per_trial``);
    * ``reset(seed=...)`` seeds the start cell, drawn uniformly over the blank
      cells; ``options={"cell": (row, col)}`` starts on that blank cell instead;
    * ``info``: ``cell`` (row, column of the animat) and ``distance`` (the
      fewest moves from there to food; the optimum of a trial is its start's);
    * ``render_mode="rgb_array"``: the maze, one ``CELL_PIXELS`` square per cell.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}
    action_space: spaces.Discrete

    def __init__(self, map: str = "woods1", reward: float = 1000.0, toroidal: bool = True,
                 max_steps: int = MAZE_MAX_STEPS,
                 render_mode: str | None = None):  # fmt: skip
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: expected one of {self.metadata['render_modes']} or "
                             f"None, got {render_mode!r}")
        if max_steps < 1:
            raise ValueError(f"max_steps: expected a whole number >= 1, got {max_steps}")
        cfg = GridConfig(kind="grid", map=str(map), reward=reward, toroidal=toroidal)
        self.world = GridWorld.from_config(cfg, Path.cwd(), np.random.default_rng())
        self.max_steps = int(max_steps)
        self.render_mode = render_mode
        self.observation_space = spaces.MultiBinary(self.world.n_inputs)
        self.action_space = spaces.Discrete(self.world.n_actions)
        self._distance = self.world.distances()
        self._steps = 0

    def _obs(self) -> np.ndarray:
        return self.world.observe().astype(np.int8)

    def _info(self) -> dict:
        pos = self.world.pos
        return {"cell": pos, "distance": self._distance.get(pos, 0)}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.world.rng = self.np_random
        self.world.reset()
        cell = (options or {}).get("cell")
        if cell is not None:
            cell = tuple(int(v) for v in cell)
            if cell not in self._distance:
                raise ValueError(f"options['cell']: {list(cell)} is not a blank cell of the maze")
            self.world.pos = cell
        self._steps = 0
        return self._obs(), self._info()

    def step(self, action):
        if self.world.pos is None:
            raise RuntimeError("MazeEnv.step: call reset() first")
        if not self.action_space.contains(action):
            raise ValueError(f"action: expected an integer in 0..{self.action_space.n - 1}, got {action!r}")
        out = self.world.move(int(action))
        self._steps += 1
        truncated = not out.terminated and self._steps >= self.max_steps
        return self._obs(), float(out.reward), bool(out.terminated), truncated, self._info()

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        grid = self.world.grid
        image = np.zeros((*grid.shape, 3), dtype=np.uint8)
        for kind, colour in COLOURS.items():
            image[grid == kind] = colour
        if self.world.pos is not None:
            image[self.world.pos] = ANIMAT
        return np.repeat(np.repeat(image, CELL_PIXELS, axis=0), CELL_PIXELS, axis=1)
