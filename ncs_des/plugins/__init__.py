"""Plugins: the hook contract, the stage table, discovery, and the built-in NCS.

``hookspecs`` is the contract (every hook typed and documented),
``stages`` the one table of stages and their defaults, ``registry`` finds
and checks plugins (built-ins and the ``ncs_des.plugins`` entry points) and
resolves a scenario's selection, ``manager`` builds a run's plugin manager,
``calling`` calls its hooks (each category its own way),
``base`` holds the plugin life cycle, and ``builtin`` the paper's NCS and
T-NCS as ordinary plugins.  docs/plugins.md is the guide for plugin authors.

What a plugin author imports: :data:`hookimpl`, :class:`Plugin` and the
helpers the built-ins use, which are part of the public API:
:func:`roulette`, :func:`match_fitness`, :func:`action_fitness`.
"""

from .base import Plugin
from .builtin.selection import action_fitness, match_fitness, roulette
from .hookspecs import hookimpl, hookspec
from .stages import DEFAULTS, STAGES

__all__ = ["DEFAULTS", "STAGES", "Plugin", "action_fitness", "hookimpl", "hookspec", "match_fitness", "roulette"]
