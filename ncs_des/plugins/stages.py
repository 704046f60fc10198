"""The one table of the learner's stages: the stage name a scenario uses in
``[learner.plugins]``, the hooks a plugin implements to serve it, and the
built-in plugin that serves it by default (the paper's NCS).

The plugin registry, the scenario's ``[learner.plugins]`` model, the learner's
stage callers and ``ncs-des plugins`` all read this table.  A stage's hooks
are not written here: each stage hook names its stage where it is declared
(``@stage_hook("match")`` in :mod:`.hookspecs`), and :attr:`Stage.hooks` is
derived from that, in the order of the hookspecs.
"""

from __future__ import annotations

from typing import NamedTuple

from . import hookspecs


class Stage(NamedTuple):
    name: str
    hooks: tuple[str, ...]
    default: str
    doc: str


def _stage(name: str, default: str, doc: str) -> Stage:
    """The stage ``name``, with the hooks that declare it as their stage."""
    return Stage(name, tuple(h for h, s in hookspecs.STAGE_OF.items() if s == name), default, doc)


STAGES: tuple[Stage, ...] = (
    _stage("representation", "mlp", "what a rule is and how it processes an input"),
    _stage("match", "extra_node", "which rules respond to an input, advocating what"),
    _stage("cover", "random_matching", "new matching rules when [M] is empty or weak"),
    _stage("select_action", "roulette", "the action, from [M]"),
    _stage("continuation", "tncs", "keep or drop a running action at a sensor sample (timed worlds)"),
    _stage("reinforce", "zcs_bucket_brigade", "fitness updates from the outcome"),
    _stage("discover", "zcs_ga", "whether and how the genetic algorithm runs"),
    _stage("select_parents", "fitness_roulette", "GA parents"),
    _stage("mutate", "self_adaptive", "mutation of offspring"),
    _stage("constructivism", "none", "growing and pruning offspring's hidden nodes"),
    _stage("delete", "inverse_fitness_roulette", "the rules offspring and covering overwrite"),
)

STAGE_NAMES: tuple[str, ...] = tuple(s.name for s in STAGES)
DEFAULTS: dict[str, str] = {s.name: s.default for s in STAGES}
#: every hook some stage needs
STAGE_HOOKS: frozenset[str] = frozenset(h for s in STAGES for h in s.hooks)
#: hooks every registered plugin is called on (observers, and any stage plugin that implements them)
OBSERVER_HOOKS: tuple[str, ...] = hookspecs.hooks_of(hookspecs.OBSERVER)
