"""Reading a scenario file: TOML, ``--set`` overrides, validation, one-line errors."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

from pydantic import ValidationError

from ..errors import ScenarioError
from ..textfiles import read_text
from ..worlds.registry import world_class
from .messages import format_validation
from .overrides import apply_override, parse_value
from .scenario import Scenario, validate_scenario


class Loaded:
    """A validated scenario with where it came from.

    ``text``: the file as written; ``raw_overrides``: the ``--set``
    ``KEY=VALUE`` strings as given (a replicate process loads the file again
    with them); ``base_dir``: where relative paths (maps) are resolved.
    The world's files are read in here (``World.embed``), so ``config``
    holds all a run reads and an error names the scenario file.  ``notes``:
    lines for the user that validation found and that are not errors.
    """

    def __init__(self, config: Scenario, path: Path, text: str, raw_overrides=(), notes=()):
        self.path = Path(path)
        self.notes = list(notes)
        self.text = text
        self.raw_overrides = list(raw_overrides)
        self.base_dir: Path | None = self.path.parent  # (None: a reader, no folder may be read)
        try:
            world = world_class(config.world.kind).embed(config.world, self.base_dir)
        except ScenarioError as exc:
            raise ScenarioError(f"{self.path}: {exc}") from None
        self.config = config if world is config.world else config.model_copy(update={"world": world})

    def resolved_json(self) -> str:
        return json.dumps(self.config.model_dump(mode="json"), indent=1, sort_keys=True)


def scenario_from_dict(data: dict, source: str, notes: list | None = None) -> Scenario:
    """Validate ``data``; a problem is a :class:`ScenarioError` naming ``source`` and the key
    (notes are appended to ``notes``)."""
    try:
        return validate_scenario(data, notes)
    except ValidationError as exc:
        raise ScenarioError(format_validation(exc, source)) from None


def as_recorded(resolved: dict, path, text: str, overrides=()) -> Loaded:
    """The scenario a partial history recorded when its run began (its
    resolved scenario, validated again), named as it was loaded then: a
    replicate process runs this, not the file, which may have changed since."""
    return Loaded(scenario_from_dict(resolved, f"{path} (as recorded)"), path, text, overrides)


def load(path, overrides=()) -> Loaded:
    """Read, override and validate a scenario file."""
    path = Path(path)
    text, data, source = read_data(path, overrides)
    notes: list[str] = []
    config = scenario_from_dict(data, source, notes)
    return Loaded(config, path, text, overrides, [f"{path}: {n}" for n in notes])


def read_data(path, overrides=()) -> tuple[str, dict, str]:
    """A scenario file read and overridden, not validated: ``(text, data, source)``, its
    text, its tables with the ``--set KEY=VALUE`` ``overrides`` applied, and the source
    its errors name (the file, and the keys set).  ``ScenarioError`` in one line."""
    path = Path(path)
    text = read_text(path, "scenario")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None
    except RecursionError:
        raise ScenarioError(f"{path}: not valid TOML: arrays or tables nested too deeply") from None
    except ValueError:  # an integer of more digits than Python converts (4,300)
        raise ScenarioError(f"{path}: not valid TOML: a number with too many digits to read") from None
    keys = apply_overrides(data, overrides, path)
    return text, data, str(path) + with_set(keys)


def apply_overrides(data: dict, overrides, where) -> list[str]:
    """Apply the ``--set KEY=VALUE`` ``overrides`` to ``data`` in order (the
    value in TOML syntax, :func:`~.overrides.parse_value`); the keys set.  An
    item without ``=``, or a list index ``data`` lacks (``where``: the scenario
    it is named against), is a one-line :class:`ScenarioError`."""
    keys = []
    for item in overrides:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ScenarioError(f"--set {item!r}: expected KEY=VALUE, e.g. --set run.trials=3000")
        try:
            apply_override(data, key, parse_value(raw.strip()))
        except (IndexError, ValueError, TypeError):
            raise ScenarioError(f"--set {key}: no such list item in {where}") from None
        keys.append(key)
    _one_time(data, keys)
    return keys


#: the keys that say when a change applies: a change has one of them
WHEN = ("at_trial", "at_time")


def _one_time(data: dict, keys) -> None:
    """``--set changes.<i>.at_time=S`` replaces that change's ``at_trial`` (and
    ``--set changes.<i>.at_trial=K`` its ``at_time``): both say when it
    applies.  A change whose two keys are both set by ``--set`` keeps both, and
    validation refuses it."""
    changes = data.get("changes")
    if not isinstance(changes, list):
        return
    given: dict[int, set[str]] = {}
    for key in keys:
        parts = key.split(".")
        if len(parts) == 3 and parts[0] == "changes" and parts[1].isdigit() and parts[2] in WHEN:
            given.setdefault(int(parts[1]), set()).add(parts[2])
    for index, which in given.items():
        if len(which) == 1 and index < len(changes) and isinstance(changes[index], dict):
            other = WHEN[1 - WHEN.index(next(iter(which)))]
            changes[index].pop(other, None)


def with_set(keys) -> str:
    """What a scenario's source adds for the keys ``--set`` gave: `` (with --set a, b)``, or nothing."""
    return " (with --set " + ", ".join(keys) + ")" if keys else ""
