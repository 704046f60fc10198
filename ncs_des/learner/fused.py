"""When a run's learner may take the compiled step of :mod:`ncs_des.compiled.step`.

The fused step does in two compiled calls what the stage hooks do one by one,
with the same kernels, so it is used only where every stage it covers is
served by the built-in plugin it repeats, unwrapped: roulette action
selection, the ZCS bucket brigade, the ZCS GA with fitness-roulette parents,
self-adaptive mutation, no or self-adaptive constructivism,
inverse-fitness-roulette deletion,
and either random covering (whose trigger the step tests; covering itself
stays the plugin's).  Any other plugin in any of those stages, or a wrapper
on one of their hooks, and the learner calls the stages one by one.
"""

from __future__ import annotations

import numpy as np

from ..compiled.step import CONSTRUCT, CONSTRUCT_RATE_MAX, GA_RATE, RATE_MAX, STEP
from ..plugins.builtin.constructivism import NoConstructivism, SelfAdaptiveConstructivism
from ..plugins.builtin.covering import CentredRandomCover, RandomMatchingCover
from ..plugins.builtin.ga import ZCSGeneticAlgorithm
from ..plugins.builtin.mutation import SelfAdaptiveMutation
from ..plugins.builtin.selection import FitnessRouletteParents, InverseFitnessRouletteDeletion, RouletteActionSelection
from ..plugins.builtin.zcs import ZCSBucketBrigade

#: stage hook -> the built-in plugin classes the fused step repeats
REPEATS: dict[str, tuple[type, ...]] = {
    "ncs_cover": (RandomMatchingCover, CentredRandomCover),
    "ncs_select_action": (RouletteActionSelection,),
    "ncs_reinforce": (ZCSBucketBrigade,),
    "ncs_discover": (ZCSGeneticAlgorithm,),
    "ncs_select_parents": (FitnessRouletteParents,),
    "ncs_mutate": (SelfAdaptiveMutation,),
    "ncs_construct": (NoConstructivism, SelfAdaptiveConstructivism),
    "ncs_select_deletion": (InverseFitnessRouletteDeletion,),
}


def serving(pm, hook: str) -> object | None:
    """The one plugin serving stage ``hook``, or None if several, a wrapper or none."""
    impls = getattr(pm.hook, hook).get_hookimpls()
    if len(impls) != 1 or impls[0].hookwrapper or impls[0].wrapper:
        return None
    return impls[0].plugin


class FusedSettings:
    """What the fused step reads besides the rule-base: the ZCS and GA
    parameters as arrays, and scratch for one GA event's offspring."""

    def __init__(self, params, mutation: SelfAdaptiveMutation, construction, n_traits: int, genome_size: int):
        self.zcs = np.array([params.beta, params.gamma, params.tau], dtype=np.float64)
        ga = np.empty(5)
        ga[GA_RATE], ga[RATE_MAX], ga[STEP] = params.ga_rate, mutation.params.rate_max, mutation.params.step
        constructs = isinstance(construction, SelfAdaptiveConstructivism)
        ga[CONSTRUCT], ga[CONSTRUCT_RATE_MAX] = constructs, construction.params.rate_max if constructs else 1.0
        self.ga = ga
        self.born = (np.empty((2, genome_size)), np.empty((n_traits, 2)), np.empty(2, dtype=np.int64),
                     np.empty((2, 2), dtype=np.int64), np.empty(2, dtype=np.int64), np.empty(2))


def fused_settings(pm, params, n_traits: int, genome_size: int) -> FusedSettings | None:
    """The fused step's settings if every stage it covers is its built-in plugin, else None."""
    plugins = {hook: serving(pm, hook) for hook in REPEATS}
    if any(type(plugins[hook]) not in classes for hook, classes in REPEATS.items()):
        return None
    mutation = plugins["ncs_mutate"]
    assert isinstance(mutation, SelfAdaptiveMutation)
    return FusedSettings(params, mutation, plugins["ncs_construct"], n_traits, genome_size)
