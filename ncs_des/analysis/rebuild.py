"""A run's learner and world brought back from a history, as they stood at a snapshot."""

from __future__ import annotations

from pathlib import Path

from ..config.loading import Loaded, scenario_from_dict
from ..config.moved import migrate_v1
from ..errors import HistoryError, ScenarioError
from ..history.reader import (
    fired_changes,
    name_of,
    opened,
    resolved_scenario,
    scenario_path,
    scenario_text,
    snapshot_index,
    snapshots,
)
from ..kernel.changes import replay
from ..plugins.registry import find_plugins
from ..runs.build import build_run
from ..worlds.gymenv import GymConfig, GymWorld
from ..worlds.registry import world_class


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
        resolved = migrate_v1(resolved, _takes(find_plugins()))
    try:
        return scenario_from_dict(resolved, f"{name}: /scenario_resolved")
    except ScenarioError as exc:
        raise HistoryError(f"{exc} (the scenario the history ran no longer validates here)") from None


def rebuild(path, run: int = 0, snapshot: int = -1):
    """``(world, learner, trial)`` of snapshot ``snapshot`` (an index into the
    run's snapshots; negative counts from the end) of run ``run``.

    The learner is built as the run built it (same scenario, plugins and
    seeds), then its population is overwritten with the snapshot; the world
    has every scenario change the run applied in the trials before ``trial``
    applied again, in the order it applied them: each with ``at_trial <
    trial`` (a change at ``at_trial == trial`` takes effect after the snapshot
    was taken), and each timed one (``at_time``) that fired in a trial before
    it (the history's ``changes_fired``, :func:`~ncs_des.history.reader.fired_changes`).
    """
    path = Path(path)
    with opened(path) as f:
        scenario_file = scenario_path(f) or "scenario.toml"
        snaps = snapshots(f, run)
        text = scenario_text(f)
        config = resolved_config(f)
        fired = fired_changes(f, run)
    k = snapshot_index(snaps, snapshot, run, path)
    trial = int(snaps["trial"][k])

    # the world's files come from the history (a map named in it is never read from a path), and a
    # gymnasium world is its embedded spaces (the module of its id is never imported)
    try:
        world_cfg = world_class(config.world.kind).embed(config.world, None)
        world = GymWorld.from_embedded(world_cfg) if isinstance(world_cfg, GymConfig) else None
    except ScenarioError as exc:
        raise HistoryError(f"{path}: cannot rebuild the run: {exc}") from None
    # named beside the history, not where the history says its scenario was: no folder a history names
    # reaches world code, and the world is made with base_dir None (nothing may be read)
    # and the rule-base a run started from (learner.init_from) is not read: the snapshot overwrites it
    learner_cfg = config.learner.model_copy(update={"init_from": None})
    loaded = Loaded(config.model_copy(update={"world": world_cfg, "learner": learner_cfg}),
                    path.parent / Path(scenario_file).name, text, [])
    loaded.base_dir = None
    try:
        world, _pm, learner = build_run(loaded, int(run), world=world)
        replay(world, config.changes, trial - 1, fired)
    except ScenarioError as exc:
        raise HistoryError(f"{path}: cannot rebuild the run: {exc}") from None

    pop = learner.pop
    if snaps["fitness"].shape[1] != pop.size:
        raise HistoryError(f"{path}: snapshot holds {snaps['fitness'].shape[1]} rules, the scenario {pop.size}")
    try:
        pop.load({key: value[k] for key, value in snaps.items() if key not in ("trial", "step")})
    except KeyError as exc:
        raise HistoryError(f"{path}: snapshot has no array {exc.args[0]!r}") from None
    except ValueError as exc:  # a gene array of another shape than the scenario's rules have
        raise HistoryError(f"{path}: run {run}'s snapshot does not fit the scenario's rules ({exc})") from None
    learner.step_count = int(snaps["step"][k])
    learner.cache.clear()
    return world, learner, trial
