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

A study that is not a grid lists its points by name instead (an ablation,
or probes that each change a few keys); a point may name its own scenario::

    [[points]]
    name = "random-cover"                                    # unique; a column of the index
    set = { "learner.plugins.cover" = "random_matching" }
    [[points]]
    name = "phototaxis"
    scenario = "../scenarios/phototaxis.toml"                # instead of the study's

With both, the points are the product of the list and the grid (the list
varies slowest).  A point is one combination, numbered in the order of the
product (the first key varies slowest).  Its scenario is the base with
``--set`` values: every ``[set]`` key, its listed point's ``set``, its grid
values and ``run.runs = replicates`` (a later value of a key wins), so its
history is the one ``ncs-des run SCENARIO --set ...`` writes.  Every point keeps the scenario's seed (common
random numbers): points differ only in their settings.  :func:`load_study`
validates the file and every point before anything runs; an invalid point is
named by its grid values and the key.
"""

from __future__ import annotations

import itertools
import math
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, TypeVar

from pydantic import AfterValidator, Field, ValidationError, field_validator, model_validator

from .. import limits
from ..config.loading import Loaded, load
from ..config.messages import format_validation
from ..config.overrides import format_value
from ..errors import NcsError, ScenarioError
from ..runs.validation import Checked
from ..strict import Strict
from ..textfiles import read_text

M = TypeVar("M", bound=Strict)


def _no_runs(table: dict) -> dict:
    if "run.runs" in table:
        raise ValueError("run.runs is the study's replicates; set replicates instead")
    return table


#: dotted scenario keys and their values, never run.runs
Settings = Annotated[dict[str, Any], AfterValidator(_no_runs)]


class Listed(Strict):
    """A point listed by name (``[[points]]``)."""

    name: str = Field(min_length=1, description="the point's name, unique in the study")
    scenario: str | None = Field(None,
                                 description="this point's scenario instead of the study's, relative to the study file")
    set: Settings = Field({}, description="dotted scenario keys set in this point, after the study's [set]")


class StudyConfig(Strict):
    """The keys of a study file."""

    title: str = ""
    description: str = ""
    scenario: str = Field(description="the base scenario, relative to the study file")
    replicates: int = Field(ge=1, le=limits.MAX_RUNS, description="run.runs of every point")
    set: Settings = Field({}, description="dotted scenario keys set in every point")
    grid: Annotated[dict[str, list], AfterValidator(_no_runs)] = Field(
        {}, description="dotted scenario keys and the values each takes (a cartesian product)")
    points: list[Listed] = Field([], description="points listed by name (with a grid: the product of both)")

    @field_validator("grid")
    @classmethod
    def _lists(cls, grid: dict) -> dict:
        for key, values in grid.items():
            if not values:
                raise ValueError(f"{key!r} has no values")
        return grid

    @field_validator("points")
    @classmethod
    def _names(cls, points: list) -> list:
        names = [p.name for p in points]
        for name in names:
            if names.count(name) > 1:
                raise ValueError(f"two points are named {name!r}")
        return points

    @model_validator(mode="after")
    def _some_points(self):
        if not self.grid and not self.points:
            raise ValueError("the grid is empty and no points are listed: name at least one grid key and its "
                             "values, or a [[points]] table")
        if "name" in self.grid:
            raise ValueError("grid: 'name' is the column of listed points; it is not a scenario key")
        return self

    @model_validator(mode="after")
    def _point_count(self):
        """The number of points, computed before any is built, at most ``limits.MAX_POINTS``."""
        count = self.point_count
        if count > limits.MAX_POINTS:
            sizes = " x ".join(
                str(n) for n in ([len(self.points)] if self.points else []) + [len(v) for v in self.grid.values()])
            raise ValueError(f"{sizes} = {count:,} points, more than the {limits.MAX_POINTS:,} a study may have "
                             f"(docs/parameters.md): split it")  # fmt: skip
        return self

    @property
    def point_count(self) -> int:
        """Listed points (or 1) times each grid key's number of values."""
        return math.prod([len(self.points) or 1, *(len(v) for v in self.grid.values())])


class Point:
    """One point of a study: its number, values (``name`` of a listed point, then
    the grid's), ``--set`` values, history file and loaded scenario; ``root``:
    the attributes of its fresh world for the history's root file, when its
    check kept them (None: the sweep builds a world for them)."""

    def __init__(self, number: int, values: dict, overrides: list[str], loaded: Loaded, own_scenario: bool = False,
                 root: dict | None = None):
        self.number = number
        self.values = values
        self.overrides = overrides
        self.loaded = loaded
        self.own_scenario = own_scenario
        self.root = root  # a fresh world's attributes for the history's root, taken when the point was checked

    @property
    def file(self) -> str:
        return f"point-{self.number:03d}.h5"

    @property
    def name(self) -> str:
        """A listed point's name, else its grid values (``key = value, ...``)."""
        return str(self.values["name"]) if "name" in self.values else describe(self.values)

    def cells(self) -> dict[str, str]:
        """The values as the index and ``study.json`` show them."""
        return shown(self.values)


def shown(values: dict) -> dict[str, str]:
    """Values as the user wrote them: a listed point's name as it is, grid values as TOML."""
    return {k: v if k == "name" else format_value(v) for k, v in values.items()}


def describe(values: dict) -> str:
    """``name = probe, learner.tau = 0.05, run.seed = 3``."""
    return ", ".join(f"{k} = {v}" for k, v in shown(values).items())


class Study:
    """A validated study: its file, its text, its config, its points and the text of its base scenario."""

    def __init__(self, path: Path, text: str, config: StudyConfig, points: list[Point], scenario_text: str):
        self.path = path
        self.text = text
        self.config = config
        self.points = points
        self.scenario = path.parent / config.scenario
        self.scenario_text = scenario_text

    @property
    def grid_keys(self) -> list[str]:
        """The index's columns of values: ``name`` if points are listed, then the grid's keys."""
        return (["name"] if self.config.points else []) + list(self.config.grid)

    def record(self) -> dict:
        """What a sweep's folder remembers of the study, to refuse another one later."""
        return {
            "study": str(self.path),
            "scenario": str(self.scenario),
            "scenario_text": self.scenario_text,
            "replicates": self.config.replicates,
            "points": [_point_record(p) for p in self.points],
        }


def _point_record(p: Point) -> dict:
    record = {"file": p.file, "values": p.cells(), "overrides": p.overrides}
    if p.own_scenario:  # a point with the study's scenario records none (as before listed points)
        record.update(scenario=str(p.loaded.path), scenario_text=p.loaded.text)
    return record


def read_study_file(path: Path, model: type[M]) -> tuple[str, M]:
    """A study file's text and its keys validated as ``model`` (a sweep's or a tuning
    study's); a problem is a one-line :class:`ScenarioError` naming the file and the key."""
    text = read_text(path, "study")
    try:
        data = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, RecursionError, ValueError) as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None
    try:
        return text, model.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(format_validation(exc, str(path))) from None


def load_study(path, validate_point: Callable[[Loaded], object] | None = None) -> Study:
    """Read and validate a study file and every point of it (``validate_point(loaded)``
    checks what loading cannot, e.g. :func:`ncs_des.runs.validation.check`; the
    :class:`~ncs_des.runs.validation.Checked` it returns gives the point its ``root``).
    A problem is a :class:`ScenarioError` naming the file, the point and the key."""
    path = Path(path)
    text, config = read_study_file(path, StudyConfig)
    points = []
    listed = config.points or [Listed(name="-")]
    for number, (named, combo) in enumerate(itertools.product(listed, itertools.product(*config.grid.values()))):
        grid = dict(zip(config.grid, combo, strict=True))
        values = ({"name": named.name} if config.points else {}) | grid
        tables = (config.set, named.set, grid, {"run.runs": config.replicates})
        overrides = [f"{k}={format_value(v)}" for table in tables for k, v in table.items()]
        try:
            loaded = load(path.parent / (named.scenario or config.scenario), overrides)
            checked = validate_point(loaded) if validate_point is not None else None
        except NcsError as exc:
            raise ScenarioError(f"{path}: point {number} ({describe(values)}): {exc}") from None
        points.append(Point(number, values, overrides, loaded, own_scenario=named.scenario is not None,
                            root=checked.root if isinstance(checked, Checked) else None))
    return Study(path, text, config, points, read_text(path.parent / config.scenario, "scenario"))
