"""The grid world's ``[world]`` keys and its change kinds."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from ...kernel.changes import ChangeBase
from ...kernel.world import WorldConfig


class GridConfig(WorldConfig):
    """A maze read from a text map (``.`` blank, ``T``/``O`` tree, ``F`` food)."""

    kind: Literal["grid"]
    map: str = Field(description="map file relative to the scenario file, or a built-in map name (woods1)")
    map_text: str | None = Field(
        None,
        description="the map itself, in the text-map format: filled in from map when the scenario is loaded "
        "(so a history holds its map); given in a scenario, it is the map and map only names it",
    )
    reward: float = Field(1000.0, gt=0, le=1e100,
                          description="reward for stepping onto food (paper: 1000; at most 1e100)")
    toroidal: bool = Field(True, description="edges wrap around (Woods1 is toroidal)")


class MoveFood(ChangeBase):
    """Move the food to cell ``to`` = [row, column] (0-based, top-left origin)."""

    kind: Literal["move_food"]
    to: tuple[int, int]
    vacated: Literal["swap", "blank"] = Field(
        "swap", description="swap: the destination's old content fills the food's old cell; blank: it becomes blank"
    )


class SetCell(ChangeBase):
    """Set one cell [row, column] to blank, tree or food."""

    kind: Literal["set_cell"]
    cell: tuple[int, int]
    to: Literal["blank", "tree", "food"]
