"""Grid mazes read from text maps: Woods1 (Wilson 1994) and any other.

Sensing (paper section 3.1): 16 bits, two per neighbour, starting with the
cell directly above and going clockwise (N, NE, E, SE, S, SW, W, NW); blank
``00``, tree ``10``, food ``11``.  Actions are the eight moves in the same
order.  Moving into a tree leaves the animat where it is (the step still
counts); moving onto food pays ``reward`` and ends the trial; the next trial
starts on a uniformly random blank cell.  Off a non-toroidal map's edge counts
as a tree.  One move is one kernel tick.
"""

from __future__ import annotations

from collections import deque
from typing import Any, cast

import numpy as np

from ...compiled.stream import integers, stream_of
from ...errors import ScenarioError
from ...kernel.outcomes import Cause, Outcome
from ...kernel.world import MoveTable, World
from .config import GridConfig, MoveFood, SetCell
from .maps import BLANK, FOOD, NAMES, TREE, check_grid, map_path, parse_map, read_map_text

CODES = {BLANK: (0, 0), TREE: (1, 0), FOOD: (1, 1)}
#: (d_row, d_col) of N, NE, E, SE, S, SW, W, NW: sensor order and action order.
MOVES = ((-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1))
MOVE_NAMES = ("N", "NE", "E", "SE", "S", "SW", "W", "NW")


class GridWorld(World[GridConfig]):
    """World ``grid``: a maze.  Public state: ``grid`` (the cells),
    ``blank_cells``, ``pos`` (the animat's cell during a trial)."""

    kind = "grid"
    trusted = True
    Config = GridConfig
    changes = (MoveFood, SetCell)
    n_actions = len(MOVES)
    #: inputs are bit strings: few distinct values, worth caching
    default_cache = 256
    goal_name = "food"

    pos: Any  # (row, column) during a trial, None before the first
    blank_cells: list[tuple[int, ...]]
    _obs: dict[tuple[int, ...], np.ndarray]
    _next: dict[tuple[int, ...], list]
    _number: dict[tuple[int, ...], int]  # blank cell -> its state in the move table
    _table: MoveTable

    def __init__(self, grid: np.ndarray, reward: float = 1000.0, toroidal: bool = True, rng=None):
        self.grid = np.array(grid, dtype=np.int64)
        self.reward = float(reward)
        self.toroidal = toroidal
        self.rng = rng if rng is not None else np.random.default_rng()
        self.n_inputs = 2 * len(MOVES)
        self.pos = None
        # outcomes are immutable: one of each serves every move
        self._moved = Outcome(0.0, False, 1, Cause.ACTION_END)
        self._fed = Outcome(self.reward, True, 1, Cause.GOAL)
        self._rebuild()

    @classmethod
    def from_config(cls, cfg: GridConfig, base_dir, rng=None) -> GridWorld:
        """The maze of ``cfg.map_text`` (or, not yet embedded, of the file
        ``cfg.map``); refused if the food cannot be reached from every blank cell."""
        cfg = cls.embed(cfg, base_dir)
        world = cls(parse_map(cast(str, cfg.map_text), f"world.map {cfg.map!r}"), cfg.reward, cfg.toroidal, rng)
        world.check_reachable("world.map: ")
        return world

    @classmethod
    def input_files(cls, cfg: GridConfig, base_dir) -> list:
        return [map_path(cfg.map, base_dir)]  # (also once read into map_text: it is the run's input)

    @classmethod
    def embed(cls, cfg: GridConfig, base_dir) -> GridConfig:
        if cfg.map_text is not None:
            return cfg
        return cfg.model_copy(update={"map_text": read_map_text(cfg.map, base_dir)})

    # -------------------------------------------------------------- layout
    def _neighbour(self, r: int, c: int, k: int):
        dr, dc = MOVES[k]
        nr, nc = r + dr, c + dc
        R, C = self.grid.shape
        if self.toroidal:
            return nr % R, nc % C
        if 0 <= nr < R and 0 <= nc < C:
            return nr, nc
        return None

    def _rebuild(self) -> None:
        """Precompute every blank cell's sensor reading and move targets."""
        check_grid(self.grid, "world")
        self.blank_cells = [tuple(int(v) for v in rc) for rc in np.argwhere(self.grid == BLANK)]
        self._obs = {}
        self._next = {}
        for r, c in self.blank_cells:
            bits: list[int] = []
            targets = []
            for k in range(len(MOVES)):
                nb = self._neighbour(r, c, k)
                cell = TREE if nb is None else self.grid[nb]
                bits.extend(CODES[int(cell)])
                targets.append((r, c) if cell == TREE else nb)
            obs = np.array(bits, dtype=np.float64)
            obs.setflags(write=False)
            self._obs[(r, c)] = obs
            self._next[(r, c)] = targets
        number = {cell: k for k, cell in enumerate(self.blank_cells)}
        self._number = number
        inputs = np.array([self._obs[cell] for cell in self.blank_cells], dtype=np.float64).reshape(-1, self.n_inputs)
        goes = [[-1 if self.grid[t] == FOOD else number[t] for t in self._next[cell]] for cell in self.blank_cells]
        self._table = MoveTable(inputs, np.array(goes, dtype=np.int64).reshape(-1, len(MOVES)), self.reward)

    def save_state(self) -> dict:
        """``grid`` (the map as the changes left it), ``pos`` and ``rng`` (the
        world stream's ``bit_generator.state``)."""
        return {"grid": self.grid.copy(), "pos": None if self.pos is None else list(self.pos),
                "rng": self.rng.bit_generator.state}  # fmt: skip

    def load_state(self, state: dict) -> None:
        grid, pos = state["grid"], state["pos"]
        if not isinstance(grid, np.ndarray) or grid.dtype != self.grid.dtype or grid.shape != self.grid.shape:
            raise ValueError(f"grid: expected a {self.grid.dtype} array of shape {self.grid.shape}")
        old = self.grid
        self.grid = grid.copy()
        try:
            self._rebuild()
            self.check_reachable()
        except ScenarioError as exc:
            self.grid = old
            self._rebuild()
            raise ValueError(f"grid: {exc}") from None
        cell = isinstance(pos, list) and all(type(v) is int for v in pos) and tuple(pos) in self._obs
        if pos is not None and not cell:
            raise ValueError(f"pos: expected None or the [row, column] of a blank cell, got {pos!r}")
        self.pos = None if pos is None else tuple(pos)
        self.rng.bit_generator.state = state["rng"]

    def sensor(self, cell) -> np.ndarray:
        """The 16-bit reading at a blank ``cell`` (row, col)."""
        return self._obs[tuple(cell)]

    def target(self, cell, action: int) -> tuple[int, int]:
        """The cell a move from blank ``cell`` lands on (``cell`` itself when a tree blocks it)."""
        return self._next[tuple(cell)][int(action)]

    # --------------------------------------------------------- the surface
    def reset(self) -> np.ndarray:
        """Start a trial on a uniformly random blank cell; return the reading."""
        # rng.integers(n), drawn by the compiled draw of the same stream (a third of the cost)
        self.pos = self.blank_cells[int(integers(stream_of(self.rng), len(self.blank_cells)))]
        return self._obs[self.pos]

    def observe(self) -> np.ndarray:
        return self._obs[self.pos]

    def move(self, action: int) -> Outcome:
        """Make one move: onto food pays and ends the trial (the animat stays
        put until the next ``reset``), anything else moves or stays."""
        target = self._next[self.pos][action]
        if self.grid[target] == FOOD:
            return self._fed
        self.pos = target
        return self._moved

    def perform(self, env, action: int):
        """The kernel's view: a move is an event of one tick."""
        return env.timeout(1, self.move(action))

    def move_table(self) -> MoveTable:
        """The blank cells in ``blank_cells`` order, their readings and where each move goes (-1: food)."""
        return self._table

    def move_state(self) -> int:
        return self._number[self.pos]

    def enter_state(self, state: int) -> None:
        self.pos = self.blank_cells[state]

    # ------------------------------------------------------------- changes
    def apply_change(self, change) -> None:
        """Apply ``move_food`` or ``set_cell``; on an error the map is left as it was."""
        grid = self.grid.copy()
        R, C = grid.shape
        if isinstance(change, MoveFood):
            key = "to"
            r, c = change.to
            if not (0 <= r < R and 0 <= c < C):
                raise ScenarioError(f"to: {[r, c]} is outside the {R}x{C} map (rows and columns count from 0)")
            foods = [tuple(int(v) for v in rc) for rc in np.argwhere(grid == FOOD)]
            if len(foods) != 1:
                raise ScenarioError(f"kind: move_food needs exactly one food cell, the map has {len(foods)}")
            displaced = grid[r, c]
            grid[r, c] = FOOD
            if foods[0] != (r, c):
                grid[foods[0]] = displaced if change.vacated == "swap" else BLANK
        else:
            key = "cell"
            r, c = change.cell
            if not (0 <= r < R and 0 <= c < C):
                raise ScenarioError(f"cell: {[r, c]} is outside the {R}x{C} map (rows and columns count from 0)")
            grid[r, c] = NAMES[change.to]
        try:
            check_grid(grid, "the map")
        except ScenarioError as exc:
            raise ScenarioError(f"{key}: after this change {exc}") from None
        old = self.grid
        self.grid = grid
        self._rebuild()
        try:
            self.check_reachable(f"{key}: after this change ")
        except ScenarioError:
            self.grid = old
            self._rebuild()
            raise

    def check_reachable(self, prefix: str = "") -> None:
        """Refuse a maze where some blank cell cannot reach food (its trials
        would all run to the step cap), naming the first such cell."""
        reached = self.distances()
        for cell in self.blank_cells:
            if cell not in reached:
                raise ScenarioError(
                    f"{prefix}food cannot be reached from the blank cell at row {cell[0]}, column {cell[1]} "
                    f"(0-based; make it a tree, or open a way to the food)"
                )

    # ------------------------------------------------------------- analysis
    def distances(self) -> dict:
        """Shortest number of moves to food from each blank cell (BFS)."""
        dist = {}
        food = {tuple(int(v) for v in rc) for rc in np.argwhere(self.grid == FOOD)}
        frontier: deque[tuple[int, ...]] = deque()
        for cell in self.blank_cells:
            if any(t in food for t in self._next[cell]):
                dist[cell] = 1
                frontier.append(cell)
        # reverse BFS: predecessors of a cell are blank cells whose move reaches it
        preds: dict[tuple[int, ...], list[tuple[int, ...]]] = {cell: [] for cell in self.blank_cells}
        for cell in self.blank_cells:
            for t in self._next[cell]:
                if t in preds and t != cell:
                    preds[t].append(cell)
        while frontier:
            cell = frontier.popleft()
            for p in preds[cell]:
                if p not in dist:
                    dist[p] = dist[cell] + 1
                    frontier.append(p)
        return dist

    def optimal_steps(self) -> float:
        """Mean shortest path to food over blank start cells (Woods1: 1.6875)."""
        d = self.distances()
        return float(np.mean([d.get(c, np.inf) for c in self.blank_cells]))

    def optimum(self) -> dict[str, float]:
        return {"optimal_steps": self.optimal_steps()}

    def render(self) -> str:
        """The map as it is now, in the text-map format."""
        inv = {BLANK: ".", TREE: "T", FOOD: "F"}
        return "\n".join("".join(inv[int(v)] for v in row) for row in self.grid)
