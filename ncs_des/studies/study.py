"""A study file: the base scenario, the settings of every point, the replicates.

::

    title = "Fig. 4: ZCS tax against weight bounds"
    scenario = "../scenarios/woods1-constructivism.toml"   # relative to this file
    replicates = 10                                          # run.runs of every point
    [set]                                                    # applied to every point
    "run.trials" = 30000
    [grid]                                                   # cartesian product of the lists
    "learner.tau" = [0.05, 0.1, 0.2]
    "params.mlp.weight_bounds" = [[-1.0, 1.0], [-inf, inf]]

A point is one combination of the grid's values, numbered in the order of
the product (the first key varies slowest).  Its scenario is the base with
``--set`` values: every ``[set]`` key, the point's grid values and
``run.runs = replicates``, so its history is the one ``ncs-des run
SCENARIO --set ...`` writes.  Every point keeps the scenario's seed (common
random numbers): points differ only in their settings.  :func:`load_study`
validates the file and every point before anything runs; an invalid point is
named by its grid values and the key.
"""

from __future__ import annotations

import itertools
import tomllib
from pathlib import Path
from typing import Any

from pydantic import Field, ValidationError, field_validator

from ..config.base import Strict
from ..config.files import read_text
from ..config.loading import Loaded, load
from ..config.messages import format_validation
from ..config.overrides import format_value
from ..errors import NcsError, ScenarioError


class StudyConfig(Strict):
    """The keys of a study file."""

    title: str = ""
    description: str = ""
    scenario: str = Field(description="the base scenario, relative to the study file")
    replicates: int = Field(ge=1, description="run.runs of every point")
    set: dict[str, Any] = Field({}, description="dotted scenario keys set in every point")
    grid: dict[str, list] = Field(description="dotted scenario keys and the values each takes (a cartesian product)")

    @field_validator("grid")
    @classmethod
    def _lists(cls, grid: dict) -> dict:
        if not grid:
            raise ValueError("the grid is empty: name at least one key and its values")
        for key, values in grid.items():
            if not values:
                raise ValueError(f"{key!r} has no values")
        return grid

    @field_validator("set", "grid")
    @classmethod
    def _no_runs(cls, table: dict) -> dict:
        if "run.runs" in table:
            raise ValueError("run.runs is the study's replicates; set replicates instead")
        return table


class Point:
    """One point of a study: its number, grid values, ``--set`` values, history file and loaded scenario."""

    def __init__(self, number: int, values: dict, overrides: list[str], loaded: Loaded):
        self.number = number
        self.values = values
        self.overrides = overrides
        self.loaded = loaded

    @property
    def file(self) -> str:
        return f"point-{self.number:03d}.h5"

    def label(self) -> str:
        return describe(self.values)


def describe(values: dict) -> str:
    """Grid values as the user wrote them: ``learner.tau = 0.05, run.seed = 3``."""
    return ", ".join(f"{k} = {format_value(v)}" for k, v in values.items())


class Study:
    """A validated study: its file, its text, its config and its points."""

    def __init__(self, path: Path, text: str, config: StudyConfig, points: list[Point]):
        self.path = path
        self.text = text
        self.config = config
        self.points = points

    @property
    def grid_keys(self) -> list[str]:
        return list(self.config.grid)

    def record(self) -> dict:
        """What a sweep's folder remembers of the study, to refuse another one later."""
        return {
            "study": str(self.path),
            "scenario": str(self.points[0].loaded.path),
            "scenario_text": self.points[0].loaded.text,
            "replicates": self.config.replicates,
            "points": [{"file": p.file, "values": {k: format_value(v) for k, v in p.values.items()},
                        "overrides": p.overrides} for p in self.points],  # fmt: skip
        }


def load_study(path, validate_point=None) -> Study:
    """Read and validate a study file and every point of it (``validate_point(loaded)``
    checks what loading cannot, e.g. :func:`ncs_des.runs.runner.validate`).
    A problem is a :class:`ScenarioError` naming the file, the point and the key."""
    path = Path(path)
    text = read_text(path, "study")
    try:
        data = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, RecursionError, ValueError) as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None
    try:
        config = StudyConfig.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(format_validation(exc, str(path))) from None
    scenario = path.parent / config.scenario
    fixed = [f"{k}={format_value(v)}" for k, v in config.set.items()]
    points = []
    for number, combo in enumerate(itertools.product(*config.grid.values())):
        values = dict(zip(config.grid, combo))
        overrides = fixed + [f"{k}={format_value(v)}" for k, v in values.items()] + [f"run.runs={config.replicates}"]
        try:
            loaded = load(scenario, overrides)
            if validate_point is not None:
                validate_point(loaded)
        except NcsError as exc:
            raise ScenarioError(f"{path}: point {number} ({describe(values)}): {exc}") from None
        points.append(Point(number, values, overrides, loaded))
    return Study(path, text, config, points)
