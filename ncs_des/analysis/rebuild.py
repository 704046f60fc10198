"""A run's learner and world brought back from a history, as they stood at a snapshot."""

from __future__ import annotations

from pathlib import Path

from ..config.loading import Loaded, scenario_from_dict
from ..config.moved import migrate_v1
from ..errors import HistoryError, ScenarioError
from ..history.reader import name_of, opened, resolved_scenario, scenario_path, scenario_text, snapshots
from ..plugins.registry import discover
from ..runs.build import build_run
from ..worlds.changes import replay
from ..worlds.grid import map_path


def _base_dirs(path: Path, scenario_file: str) -> list[Path]:
    """Folders a relative map may be relative to: the original scenario's
    folder, and (when that path was itself relative, i.e. relative to a cwd we
    no longer know) the history file's folder."""
    sp = Path(scenario_file)
    dirs = [sp.parent]
    if not sp.is_absolute():
        dirs.append(path.parent / sp.parent)
    return dirs


def _takes(registry):
    def takes(plugin: str, key: str) -> bool:
        try:
            model = registry.find(plugin).Params
        except LookupError:
            return False
        return model is not None and key in model.model_fields

    return takes


def resolved_config(path):
    """The validated scenario a history ran (a format 1 history's moved keys
    put where they are now); :class:`HistoryError` if it no longer validates."""
    with opened(path) as f:
        resolved = resolved_scenario(f)
        version = int(f.attrs.get("format_version", 1))
        name = name_of(f)
    if version == 1:
        resolved = migrate_v1(resolved, _takes(discover()))
    try:
        return scenario_from_dict(resolved, f"{name}: /scenario_resolved")
    except ScenarioError as exc:
        raise HistoryError(f"{exc} (the scenario the history ran no longer validates here)") from None


def rebuild(path, run: int = 0, snapshot: int = -1):
    """``(world, learner, trial)`` of snapshot ``snapshot`` (an index into the
    run's snapshots; negative counts from the end) of run ``run``.

    The learner is built as the run built it (same scenario, plugins and
    seeds), then its population is overwritten with the snapshot; the world
    has every scenario change with ``at_trial < trial`` applied, in order (a
    change at ``at_trial == trial`` takes effect after the snapshot was taken).
    """
    path = Path(path)
    with opened(path) as f:
        scenario_file = scenario_path(f) or "scenario.toml"
        snaps = snapshots(f, run)
        text = scenario_text(f)
        config = resolved_config(f)
    if not snaps:
        raise HistoryError(f"{path}: run {run} has no population snapshots")
    count = len(snaps["trial"])
    if not -count <= int(snapshot) < count:
        raise HistoryError(
            f"{path}: snapshot {snapshot} is out of range: run {run} has {count} "
            f"snapshot{'s' if count != 1 else ''} (indices 0..{count - 1}, or negative from the end)"
        )
    k = int(snapshot) % count
    trial = int(snaps["trial"][k])

    map_name = getattr(config.world, "map", None)
    bases = _base_dirs(path, scenario_file)
    base = bases[0]
    if map_name is not None:
        found = [b for b in bases if map_path(map_name, b).is_file()]
        if not found:
            raise HistoryError(
                f"{path}: cannot find the map {map_name!r} of the scenario "
                f"(looked in {', '.join(repr(str(b)) for b in bases)})"
            )
        base = found[0]
    # Loaded takes the scenario path and resolves maps against its folder
    loaded = Loaded(config, base / Path(scenario_file).name, text, [])
    try:
        world, _pm, learner = build_run(loaded, int(run))
        replay(world, config.changes, trial - 1)
    except ScenarioError as exc:
        raise HistoryError(f"{path}: cannot rebuild the run: {exc}") from None

    pop = learner.pop
    if snaps["fitness"].shape[1] != pop.size:
        raise HistoryError(f"{path}: snapshot holds {snaps['fitness'].shape[1]} rules, the scenario {pop.size}")
    try:
        pop.load({key: value[k] for key, value in snaps.items() if key not in ("trial", "step")})
    except KeyError as exc:
        raise HistoryError(f"{path}: snapshot has no array {exc.args[0]!r}") from None
    learner.step_count = int(snaps["step"][k])
    learner.cache.clear()
    return world, learner, trial
