"""The one table of the learner's stages: the stage name a scenario uses in
``[learner.plugins]``, the hooks a plugin implements to serve it, and the
built-in plugin that serves it by default (the paper's NCS).

The plugin registry, the scenario's ``[learner.plugins]`` model, the learner's
stage callers and ``ncs-des plugins`` all read this table.
"""

from __future__ import annotations

from typing import NamedTuple


class Stage(NamedTuple):
    name: str
    hooks: tuple[str, ...]
    default: str
    doc: str


STAGES: tuple[Stage, ...] = (
    Stage("representation", ("ncs_gene_specs", "ncs_forward"), "mlp", "what a rule is and how it processes an input"),
    Stage("match", ("ncs_match", "ncs_n_outputs"), "extra_node", "which rules respond to an input, advocating what"),
    Stage("cover", ("ncs_cover",), "random_matching", "new matching rules when [M] is empty or weak"),
    Stage("select_action", ("ncs_select_action",), "roulette", "the action, from [M]"),
    Stage("continuation", ("ncs_continue",), "tncs", "keep or drop a running action at a sensor sample (timed worlds)"),
    Stage("reinforce", ("ncs_reinforce",), "zcs_bucket_brigade", "fitness updates from the outcome"),
    Stage("discover", ("ncs_discover",), "zcs_ga", "whether and how the genetic algorithm runs"),
    Stage("select_parents", ("ncs_select_parents",), "fitness_roulette", "GA parents"),
    Stage("mutate", ("ncs_mutate",), "self_adaptive", "mutation of offspring"),
    Stage("constructivism", ("ncs_construct",), "none", "growing and pruning offspring's hidden nodes"),
    Stage("delete", ("ncs_select_deletion",), "inverse_fitness_roulette", "the rules offspring and covering overwrite"),
)

STAGE_NAMES: tuple[str, ...] = tuple(s.name for s in STAGES)
DEFAULTS: dict[str, str] = {s.name: s.default for s in STAGES}
#: every hook some stage needs
STAGE_HOOKS: frozenset[str] = frozenset(h for s in STAGES for h in s.hooks)
#: hooks every registered plugin is called on (observers, and any stage plugin that implements them)
OBSERVER_HOOKS: tuple[str, ...] = ("ncs_run_start", "ncs_step", "ncs_trial_end", "ncs_change", "ncs_run_end")
#: hooks of a plugin's per-run state across a checkpoint (any plugin may implement them)
STATE_HOOKS: tuple[str, ...] = ("ncs_checkpoint", "ncs_restore")
