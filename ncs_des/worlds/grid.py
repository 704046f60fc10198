"""Grid mazes read from text maps: Woods1 (Wilson 1994) and any other.

Map format: one row per line, ``.`` blank, ``T`` or ``O`` tree, ``F`` food;
lines starting with ``#`` are comments.  All rows must have the same length.

Sensing (paper section 3.1): 16 bits, two per neighbour, starting with the
cell directly above and going clockwise (N, NE, E, SE, S, SW, W, NW); blank
``00``, tree ``10``, food ``11``.  Actions are the eight moves in the same
order.  Moving into a tree leaves the animat where it is (the step still
counts); moving onto food pays ``reward`` and ends the trial; the next trial
starts on a uniformly random blank cell.  Off a non-toroidal map's edge counts
as a tree.
"""

from __future__ import annotations

from collections import deque
from pathlib import Path

import numpy as np

from ..errors import ScenarioError
from ..kernel.events import ACTION_END, GOAL, Outcome

BLANK, TREE, FOOD = 0, 1, 2
CODES = {BLANK: (0, 0), TREE: (1, 0), FOOD: (1, 1)}
CHARS = {".": BLANK, "T": TREE, "O": TREE, "F": FOOD}
NAMES = {"blank": BLANK, "tree": TREE, "food": FOOD}
#: (d_row, d_col) of N, NE, E, SE, S, SW, W, NW: sensor order and action order.
MOVES = ((-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1))
MOVE_NAMES = ("N", "NE", "E", "SE", "S", "SW", "W", "NW")


MAPS_DIR = Path(__file__).parent / "maps"


def builtin_maps() -> list:
    return sorted(p.stem for p in MAPS_DIR.glob("*.txt"))


def map_path(name: str, base_dir) -> Path:
    """A map given as a path relative to the scenario's folder, or by the
    name of a built-in map (``woods1``)."""
    path = Path(base_dir) / name
    if not path.exists() and (MAPS_DIR / f"{name}.txt").exists():
        return MAPS_DIR / f"{name}.txt"
    return path


def parse_map(text: str, source: str = "map") -> np.ndarray:
    """Text -> ``(rows, cols)`` int array of BLANK/TREE/FOOD, with checks."""
    rows = [ln.strip() for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not rows:
        raise ScenarioError(f"{source}: the map is empty")
    width = len(rows[0])
    grid = np.zeros((len(rows), width), dtype=np.int64)
    for r, line in enumerate(rows):
        if len(line) != width:
            raise ScenarioError(f"{source}: map row {r + 1} has {len(line)} cells, expected {width} like row 1")
        for c, ch in enumerate(line):
            if ch not in CHARS:
                raise ScenarioError(
                    f"{source}: map row {r + 1}, column {c + 1}: unknown cell {ch!r} (expected one of . T O F)"
                )
            grid[r, c] = CHARS[ch]
    check_grid(grid, source)
    return grid


def check_grid(grid: np.ndarray, source: str) -> None:
    if not (grid == FOOD).any():
        raise ScenarioError(f"{source}: the map has no food cell (F)")
    if not (grid == BLANK).any():
        raise ScenarioError(f"{source}: the map has no blank cell (.) to start a trial from")


class GridWorld:
    """A maze; ``reset``/``step`` as in Gymnasium, ``perform`` for the kernel."""

    n_actions = len(MOVES)
    #: inputs are bit strings: few distinct values, worth caching
    default_cache = 256

    def __init__(self, grid: np.ndarray, reward: float = 1000.0, toroidal: bool = True, rng=None):
        self.grid = np.array(grid, dtype=np.int64)
        self.reward = float(reward)
        self.toroidal = toroidal
        self.rng = rng if rng is not None else np.random.default_rng()
        self.n_inputs = 2 * len(MOVES)
        self.pos = None
        self._rebuild()

    @classmethod
    def from_config(cls, cfg, base_dir: Path, rng=None) -> "GridWorld":
        path = map_path(cfg.map, base_dir)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise ScenarioError(
                f"world.map: cannot read map {str(path)!r}: {exc.strerror or exc} "
                f"(built-in maps: {', '.join(builtin_maps())})"
            ) from None
        return cls(parse_map(text, f"world.map {str(path)!r}"), cfg.reward, cfg.toroidal, rng)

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
            bits = []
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

    def sensor(self, cell) -> np.ndarray:
        """The 16-bit reading at a blank ``cell`` (row, col)."""
        return self._obs[tuple(cell)]

    # --------------------------------------------------------- the surface
    def reset(self) -> np.ndarray:
        """Start a trial on a uniformly random blank cell; return the reading."""
        self.pos = self.blank_cells[int(self.rng.integers(len(self.blank_cells)))]
        return self._obs[self.pos]

    def observe(self) -> np.ndarray:
        return self._obs[self.pos]

    def step(self, action: int):
        """Move; return ``(reading, reward, done)``."""
        target = self._next[self.pos][action]
        if self.grid[target] == FOOD:
            return None, self.reward, True
        self.pos = target
        return self._obs[target], 0.0, False

    def perform(self, env, action: int):
        """The kernel's view: a grid move is an event of duration 1."""
        _, reward, done = self.step(action)
        return env.timeout(1, Outcome(reward, done, 1, GOAL if done else ACTION_END))

    # ------------------------------------------------------------- changes
    def apply_change(self, change) -> None:
        """Apply a scenario change (``move_food`` or ``set_cell``).

        Errors start with the change's key (``to: ...``) so the caller can
        prefix ``changes.<i>.``; the map is left as it was."""
        grid = self.grid.copy()
        R, C = grid.shape
        if change.kind == "move_food":
            key = "to"
            r, c = change.to
            if not (0 <= r < R and 0 <= c < C):
                raise ScenarioError(f"to: {[r, c]} is outside the {R}x{C} map (rows and columns count from 0)")
            old = [tuple(int(v) for v in rc) for rc in np.argwhere(grid == FOOD)]
            if len(old) != 1:
                raise ScenarioError(f"kind: move_food needs exactly one food cell, the map has {len(old)}")
            displaced = grid[r, c]
            grid[r, c] = FOOD
            if old[0] != (r, c):
                grid[old[0]] = displaced if change.vacated == "swap" else BLANK
        elif change.kind == "set_cell":
            key = "cell"
            r, c = change.cell
            if not (0 <= r < R and 0 <= c < C):
                raise ScenarioError(f"cell: {[r, c]} is outside the {R}x{C} map (rows and columns count from 0)")
            grid[r, c] = NAMES[change.to]
        else:
            raise ScenarioError(f"kind: {change.kind!r} does not apply to a grid world")
        try:
            check_grid(grid, "the map")
        except ScenarioError as exc:
            raise ScenarioError(f"{key}: after this change {exc}") from None
        self.grid = grid
        self._rebuild()

    # ------------------------------------------------------------- analysis
    def distances(self) -> dict:
        """Shortest number of moves to food from each blank cell (BFS)."""
        dist = {}
        food = {tuple(int(v) for v in rc) for rc in np.argwhere(self.grid == FOOD)}
        frontier = deque()
        for cell in self.blank_cells:
            if any(t in food for t in self._next[cell]):
                dist[cell] = 1
                frontier.append(cell)
        # reverse BFS: predecessors of a cell are blank cells whose move reaches it
        preds = {cell: [] for cell in self.blank_cells}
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

    def render(self) -> str:
        inv = {BLANK: ".", TREE: "T", FOOD: "F"}
        return "\n".join("".join(inv[int(v)] for v in row) for row in self.grid)
