"""The package's worlds as Gymnasium environments (``gymnasium.make``).

==================================  =====================================  ======================================
id                                  environment                            arguments (``gymnasium.make`` kwargs)
==================================  =====================================  ======================================
``ncs_des/Woods1-v0``               :class:`~.maze.MazeEnv`, Woods1         ``reward``, ``max_steps``, ``render_mode``
``ncs_des/Maze-v0``                 :class:`~.maze.MazeEnv`                 ``map`` (a built-in name or a text-map
                                                                           path), ``toroidal``, and the above
``ncs_des/Phototaxis-v0``           :class:`~.arena.ArenaEnv`, no box      ``max_action_seconds``,
                                                                           ``max_episode_seconds``, ``render_mode``,
                                                                           ``arena`` (more ``[world]`` keys)
``ncs_des/PhototaxisObstacle-v0``   :class:`~.arena.ArenaEnv`, box and IR  the same
==================================  =====================================  ======================================

The maze ids are registered with ``max_episode_steps`` = :data:`MAZE_MAX_STEPS`,
the moves after which :class:`~.maze.MazeEnv` truncates by default, so
``spec.max_episode_steps`` says so and ``gymnasium.make`` wraps them in a
``TimeLimit`` at that same step (an episode still ends there, once; the one
change: food found on exactly that step is terminated *and* truncated, as
Gymnasium's wrapper makes it).  ``max_steps=N`` or ``gymnasium.make(...,
max_episode_steps=N)`` ends an episode at the smaller of the two.  The arena
ids truncate on simulated time (``max_episode_seconds``), not on a count of
steps, so their ``max_episode_steps`` stays None.

They are registered when Gymnasium is imported in a process that has
imported ``ncs_des`` (in either order: :func:`install` hooks the import), or
by ``gymnasium.make("ncs_des.envs:ncs_des/Woods1-v0")``, Gymnasium's own
"import this module first" form.  Gymnasium 1.x has no plugin entry points,
so there is no registration without one of those.  This module imports
Gymnasium only when it registers.
"""

from __future__ import annotations

import importlib.util
import sys

#: moves after which a maze episode is truncated (``MazeEnv``'s default ``max_steps``)
MAZE_MAX_STEPS = 10_000
#: id -> (entry point, default kwargs)
ENVS: dict[str, tuple[str, dict]] = {
    "ncs_des/Woods1-v0": ("ncs_des.envs.maze:MazeEnv", {"map": "woods1"}),
    "ncs_des/Maze-v0": ("ncs_des.envs.maze:MazeEnv", {}),
    "ncs_des/Phototaxis-v0": ("ncs_des.envs.arena:ArenaEnv", {"box": False}),
    "ncs_des/PhototaxisObstacle-v0": ("ncs_des.envs.arena:ArenaEnv", {"box": True}),
}
#: id -> the ``max_episode_steps`` it is registered with (ids not named: None, no step limit)
MAX_EPISODE_STEPS = {"ncs_des/Woods1-v0": MAZE_MAX_STEPS, "ncs_des/Maze-v0": MAZE_MAX_STEPS}


def register() -> None:
    """Register every id of :data:`ENVS` with Gymnasium (again: a no-op)."""
    import gymnasium  # lazy: Gymnasium is imported only when it registers

    for env_id, (entry_point, kwargs) in ENVS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry_point, kwargs=dict(kwargs),
                               max_episode_steps=MAX_EPISODE_STEPS.get(env_id))  # fmt: skip


class _RegisterAfterImport:
    """A meta-path finder that lets Gymnasium import as usual, then registers :data:`ENVS`."""

    def find_spec(self, name, path=None, target=None):
        if name != "gymnasium":
            return None
        sys.meta_path.remove(self)  # once, and not while the other finders look for the real spec
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None:
            return spec
        loader = spec.loader
        original = loader.exec_module

        def exec_module(module):
            original(module)
            register()

        loader.exec_module = exec_module  # type: ignore[method-assign]  # the loader's own, wrapped once
        return spec


def install() -> None:
    """Register now if Gymnasium is imported already, else as soon as it is (called by ``import ncs_des``)."""
    if "gymnasium" in sys.modules:
        if hasattr(sys.modules["gymnasium"], "register"):  # not while Gymnasium itself is half imported
            register()
        return
    if not any(isinstance(f, _RegisterAfterImport) for f in sys.meta_path):
        sys.meta_path.insert(0, _RegisterAfterImport())
