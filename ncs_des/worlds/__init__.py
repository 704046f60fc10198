"""Worlds: what an agent senses and acts on.

``base`` declares the interface (:class:`World`, and :class:`TimedWorld` for
worlds whose actions last), ``check`` the conformance check any world author
can run, ``registry`` the world kinds (built-in and from the
``ncs_des.worlds`` entry points), ``changes`` the scheduled non-stationary
changes.  The built-in kinds: ``grid`` (text-map mazes, Woods1),
``arena`` (the paper's robot, on pymunk) and ``gymnasium`` (any registered
Gymnasium environment, :mod:`.gymenv`).  The other way round, the worlds as
Gymnasium environments, is :mod:`ncs_des.envs`.
"""

from ..kernel.changes import ChangeBase, ChangeSchedule, replay
from ..kernel.world import TimedWorld, World, WorldConfig
from .check import WorldCheckError, check_world
from .registry import ENTRY_POINT_GROUP, make_world, world_class, world_kinds

__all__ = [
    "ENTRY_POINT_GROUP", "ChangeBase", "ChangeSchedule", "TimedWorld", "World", "WorldCheckError", "WorldConfig",
    "check_world", "make_world", "replay", "world_class", "world_kinds",
]
