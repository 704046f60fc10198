"""Checking a scenario for running, once, before any output exists.

:func:`check` does what loading cannot (the world, its checkpointing, every
change, the memory of the replicates at once, a package's world kind, the
history's size against the free disk) and returns a :class:`Checked`: what a
run needs of it afterwards, so that nothing is checked, nor the world built,
again.  :func:`validate` is the same check, answering only the disk estimate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config.loading import Loaded
from ..errors import NcsError, ScenarioError
from ..history.segments import world_attrs
from ..kernel.changes import change_tick, replay
from ..kernel.world import TimedWorld
from ..plugins.validation import check_combination
from ..worlds.check import check_third_party
from ..worlds.registry import make_world
from . import checkpoint
from .build import build_run
from .memory import check_disk, check_memory, describe_disk


@dataclass(frozen=True)
class Checked:
    """A scenario checked for running (:func:`check`).

    ``loaded``: the scenario; ``parallel``: the replicates its memory was
    checked for at once; ``disk``: the history's estimated size against the
    free disk, as text (None when no folder was given); ``root``: the
    attributes of a fresh world for the history's root file
    (:func:`~ncs_des.history.segments.world_attrs`), taken before the checks
    changed the world (None unless asked for)."""

    loaded: Loaded
    parallel: int = 1
    disk: str | None = None
    root: dict | None = None


def check(loaded: Loaded, parallel: int = 1, folder=None, root: bool = False) -> Checked:
    """Check what loading cannot: the world (its map), that it can be
    checkpointed, every change, applied in order to a scratch world, that
    ``parallel`` replicates at once fit in memory, a package's world kind its
    short check_world, and (``folder``: where the history will be written) that
    its history fits on that disk (:mod:`.memory`), before any output exists.
    (Loading checked every key, and every selected plugin against the hooks.)
    With ``learner.init_from``, the rule-base file is read and fitted to a
    learner of the scenario (:mod:`.initial`).
    Errors name the scenario file and the key.  The world is built once, from
    ``default_rng(0)``; with ``root``, the attributes of it fresh are kept for
    the history's root file (a run that will write one)."""
    cfg = loaded.config
    try:
        world = make_world(cfg.world, loaded.base_dir, np.random.default_rng(0))
        attrs = world_attrs(world) if root else None  # before a change or a state round trip alters it
        check_combination(cfg, world)  # each plugin's ncs_validate
        checkpoint.check_state(world)
        check_change_times(cfg, world)
        replay(world, cfg.changes)
        check_memory(cfg, world, parallel)
        check_third_party(cfg.world, loaded.base_dir)  # a package's world kind: a short seeded check_world
        disk = describe_disk(*check_disk(cfg, world, folder), folder) if folder is not None else None
    except NcsError as exc:  # a ScenarioError or any other of the user's to fix: named by the scenario file
        raise ScenarioError(f"{loaded.path}: {exc}") from None
    if cfg.learner.init_from is not None:  # the rule-base file read and fitted to a learner of the scenario
        build_run(loaded, 0, world=world)  # (its errors name the scenario file and the key already)
    return Checked(loaded, parallel, disk, attrs)


def check_change_times(cfg, world) -> None:
    """Refuse a timed change (``at_time``) that no run of ``cfg`` can reach: in a
    :class:`~ncs_des.kernel.world.TimedWorld` one whose tick is beyond
    ``run.trials`` trials at the trials' time limit (``max_trial_ticks``) each.
    (Time outside the trials, a goal's turnaround, is not counted: a change
    that only it could reach is refused as well.)  A world whose actions are
    one event declares no such limit: nothing is refused."""
    if not isinstance(world, TimedWorld):
        return
    limit = cfg.run.trials * world.max_trial_ticks
    for i, change in enumerate(cfg.changes):
        if change.timed and change_tick(change, world.tick_seconds) > limit:  # (NEVER for a time past every tick)
            seconds = limit * world.tick_seconds
            raise ScenarioError(
                f"changes.{i}.at_time: {change.at_time:g} s is beyond the run, which can never fire it: expected at "
                f"most {seconds:g} s ({cfg.run.trials} trials of at most {world.max_trial_ticks * world.tick_seconds:g}"
                " s each)")  # fmt: skip


def validate(loaded: Loaded, parallel: int = 1, folder=None) -> str | None:
    """:func:`check`, answering the history's estimated size against the free
    disk of ``folder``, as text (None without ``folder``)."""
    return check(loaded, parallel, folder).disk
