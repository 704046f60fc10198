"""Text maps: reading, checking and finding them.

Format: one row per line, ``.`` blank, ``T`` or ``O`` tree, ``F`` food;
lines starting with ``#`` are comments.  All rows must have the same length.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...errors import ScenarioError
from ...textfiles import read_text

BLANK, TREE, FOOD = 0, 1, 2
CHARS = {".": BLANK, "T": TREE, "O": TREE, "F": FOOD}
NAMES = {"blank": BLANK, "tree": TREE, "food": FOOD}
MAPS_DIR = Path(__file__).parent / "maps"
#: the most cells a map may have (a world precomputes every blank cell's reading)
MAX_CELLS = 65_536


def builtin_maps() -> list:
    return sorted(p.stem for p in MAPS_DIR.glob("*.txt"))


def builtin_map(name: str) -> Path | None:
    """The file of built-in map ``name`` (``woods1``), None if ``name`` is not
    one: a name holding a folder separator, ``..`` or an absolute path is
    never one (``MAPS_DIR / "/abs"`` would be ``/abs``)."""
    return MAPS_DIR / f"{name}.txt" if name in builtin_maps() else None


def map_path(name: str, base_dir) -> Path | None:
    """A map given as a path relative to the scenario's folder, or by the
    name of a built-in map (``woods1``); ``base_dir`` None: built-in maps only
    (None if ``name`` is not one: a reader never reads a path a history names)."""
    builtin = builtin_map(name)
    if base_dir is None:
        return builtin
    path = Path(base_dir) / name
    if not path.exists() and builtin is not None:
        return builtin
    return path


def read_map_text(name: str, base_dir) -> str:
    """The text of map ``name`` (see :func:`map_path`); errors name ``world.map``."""
    path = map_path(name, base_dir)
    if path is None:
        raise ScenarioError(
            f"world.map: {name!r} is not a built-in map ({', '.join(builtin_maps())}), and a map a history "
            f"names is never read from a path (this history is older than histories holding their map)"
        )
    try:
        return read_text(path, "map")
    except ScenarioError as exc:
        raise ScenarioError(f"world.map: {exc} (built-in maps: {', '.join(builtin_maps())})") from None


def parse_map(text: str, source: str = "map") -> np.ndarray:
    """Text -> ``(rows, cols)`` int array of BLANK/TREE/FOOD, with checks
    (at most ``MAX_CELLS`` cells)."""
    rows = [ln.strip() for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not rows:
        raise ScenarioError(f"{source}: the map is empty")
    width = len(rows[0])
    if len(rows) * width > MAX_CELLS:
        raise ScenarioError(f"{source}: {len(rows):,} rows of {width:,} cells is more than the "
                            f"{MAX_CELLS:,} cells a map may have")
    grid = np.zeros((len(rows), width), dtype=np.int64)
    for r, line in enumerate(rows):
        if len(line) != width:
            raise ScenarioError(f"{source}: map row {r + 1} has {len(line)} cells, expected {width} like row 1")
        for c, ch in enumerate(line):
            if ch not in CHARS:  # not echoed: the file may be anything but a map
                raise ScenarioError(f"{source}: map row {r + 1}, column {c + 1}: not a map cell "
                                    "(expected one of . T O F)")
            grid[r, c] = CHARS[ch]
    check_grid(grid, source)
    return grid


def check_grid(grid: np.ndarray, source: str) -> None:
    if not (grid == FOOD).any():
        raise ScenarioError(f"{source}: the map has no food cell (F)")
    if not (grid == BLANK).any():
        raise ScenarioError(f"{source}: the map has no blank cell (.) to start a trial from")
