"""The grid world: text-map mazes such as Woods1 (``maps/`` holds the built-in maps)."""

from .config import GridConfig, MoveFood, SetCell
from .maps import BLANK, FOOD, MAPS_DIR, TREE, builtin_maps, map_path, parse_map
from .world import MOVE_NAMES, MOVES, GridWorld

__all__ = [
    "BLANK", "FOOD", "MAPS_DIR", "MOVES", "MOVE_NAMES", "TREE", "GridConfig", "GridWorld", "MoveFood", "SetCell",
    "builtin_maps", "map_path", "parse_map",
]
