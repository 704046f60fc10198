"""Text maps: reading, checking and finding them.

Format: one row per line, ``.`` blank, ``T`` or ``O`` tree, ``F`` food;
lines starting with ``#`` are comments.  All rows must have the same length.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...config.files import read_text
from ...errors import ScenarioError

BLANK, TREE, FOOD = 0, 1, 2
CHARS = {".": BLANK, "T": TREE, "O": TREE, "F": FOOD}
NAMES = {"blank": BLANK, "tree": TREE, "food": FOOD}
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


def read_map(name: str, base_dir) -> np.ndarray:
    """The grid of map ``name`` (see :func:`map_path`); errors name ``world.map``."""
    path = map_path(name, base_dir)
    try:
        text = read_text(path, "map")
    except ScenarioError as exc:
        raise ScenarioError(f"world.map: {exc} (built-in maps: {', '.join(builtin_maps())})") from None
    return parse_map(text, f"world.map {str(path)!r}")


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
            if ch not in CHARS:  # not echoed: the file may be anything but a map
                raise ScenarioError(f"{source}: map row {r + 1}, column {c + 1}: not a map cell (expected one of . T O F)")
            grid[r, c] = CHARS[ch]
    check_grid(grid, source)
    return grid


def check_grid(grid: np.ndarray, source: str) -> None:
    if not (grid == FOOD).any():
        raise ScenarioError(f"{source}: the map has no food cell (F)")
    if not (grid == BLANK).any():
        raise ScenarioError(f"{source}: the map has no blank cell (.) to start a trial from")
