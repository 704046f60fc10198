"""Keys that moved from ``[learner]`` into a plugin's ``[params.NAME]`` (format
version 2), for the error that says where a key went and for reading the
resolved scenario of a format 1 history."""

from __future__ import annotations

import copy

#: old ``[learner]`` key -> where it is now (the error message)
MOVED = {
    "weight_init": "params.mlp.weight_init (or params.rbf.weight_init)",
    "weight_bounds": "params.mlp.weight_bounds (or params.rbf.weight_bounds)",
    "bias": "params.mlp.bias (or params.rbf.bias)",
    "mutation_step": "params.self_adaptive.step",
    "rate_max": "params.self_adaptive.rate_max (and params.self_adaptive_constructivism.rate_max)",
    "rbf_centre_init": "params.rbf.centre_init",
    "rbf_spread_init": "params.rbf.spread_init",
    "rbf_spread_min": "params.rbf.spread_min",
    "cover_batch": "params.random_matching.batch (or params.centred_random.batch)",
    "cover_max_tries": "params.random_matching.max_tries (or params.centred_random.max_tries)",
    "match_threshold": "params.extra_node.threshold (or params.any_positive.threshold)",
    "reward_discount": "params.tncs_semi_markov.reward_discount",
    "internal_discount": "params.tncs_semi_markov.internal_discount",
    "bump_ends_chain": "params.tncs_semi_markov.bump_ends_chain",
    "ga_per_trial": "params.tncs_trial_end_ga.per_trial",
}

#: old ``[learner]`` key -> ((stage, parameter), ...): the stage whose plugin takes it now
TO_STAGE = {
    "weight_init": (("representation", "weight_init"),),
    "weight_bounds": (("representation", "weight_bounds"),),
    "bias": (("representation", "bias"),),
    "mutation_step": (("mutate", "step"),),
    "rate_max": (("mutate", "rate_max"), ("constructivism", "rate_max")),
    "rbf_centre_init": (("representation", "centre_init"),),
    "rbf_spread_init": (("representation", "spread_init"),),
    "rbf_spread_min": (("representation", "spread_min"),),
    "cover_batch": (("cover", "batch"),),
    "cover_max_tries": (("cover", "max_tries"),),
    "match_threshold": (("match", "threshold"),),
    "reward_discount": (("reinforce", "reward_discount"),),
    "internal_discount": (("reinforce", "internal_discount"),),
    "bump_ends_chain": (("reinforce", "bump_ends_chain"),),
    "ga_per_trial": (("discover", "per_trial"),),
}


def migrate_v1(resolved: dict, takes) -> dict:
    """A format 1 resolved scenario with its moved keys put where they are now.

    ``takes(plugin, parameter)`` says whether the named plugin has that
    parameter (a moved key the selected plugin does not take is dropped: the
    old learner carried every scheme's keys)."""
    data = copy.deepcopy(resolved)
    learner = data.setdefault("learner", {})
    choice = learner.get("plugins", {})
    params = data.setdefault("params", {})
    for old, places in TO_STAGE.items():
        if old not in learner:
            continue
        value = learner.pop(old)
        for stage, key in places:
            plugin = choice.get(stage)
            if plugin is not None and takes(plugin, key):
                params.setdefault(plugin, {})[key] = value
    return data
