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

:class:`AccuracySettings` says the same of the accuracy-based NCS's four
built-in stages, which only the compiled moves (:mod:`.moves`) take fused.
"""

from __future__ import annotations

import numpy as np

from ..compiled import continuation
from ..compiled import xcs as xcs_kernels
from ..compiled.step import CONSTRUCT, CONSTRUCT_RATE_MAX, GA_RATE, RATE_MAX, STEP
from ..plugins.builtin.constructivism import NoConstructivism, SelfAdaptiveConstructivism
from ..plugins.builtin.covering import CentredRandomCover, RandomMatchingCover
from ..plugins.builtin.ga import ZCSGeneticAlgorithm
from ..plugins.builtin.matching import AnyPositiveMatch
from ..plugins.builtin.mutation import SelfAdaptiveMutation
from ..plugins.builtin.rbf import RBF
from ..plugins.builtin.selection import FitnessRouletteParents, InverseFitnessRouletteDeletion, RouletteActionSelection
from ..plugins.builtin.tncs import TNCSContinuation, settle
from ..plugins.builtin.xcs import XCSDeletion, XCSGeneticAlgorithm, XCSPredictionArray, XCSReinforcement
from ..plugins.builtin.zcs import ZCSBucketBrigade

#: the stages both compiled credits take as their built-in plugins: covering (whose trigger they
#: test), mutation and constructivism
SHARED: dict[str, tuple[type, ...]] = {
    "ncs_cover": (RandomMatchingCover, CentredRandomCover),
    "ncs_mutate": (SelfAdaptiveMutation,),
    "ncs_construct": (NoConstructivism, SelfAdaptiveConstructivism),
}
#: stage hook -> the built-in plugin classes the fused step repeats
REPEATS: dict[str, tuple[type, ...]] = {
    **SHARED,
    "ncs_select_action": (RouletteActionSelection,),
    "ncs_reinforce": (ZCSBucketBrigade,),
    "ncs_discover": (ZCSGeneticAlgorithm,),
    "ncs_select_parents": (FitnessRouletteParents,),
    "ncs_select_deletion": (InverseFitnessRouletteDeletion,),
}


def serving(pm, hook: str) -> object | None:
    """The one plugin serving stage ``hook``, or None if several, a wrapper or none."""
    impls = getattr(pm.hook, hook).get_hookimpls()
    if len(impls) != 1 or impls[0].hookwrapper or impls[0].wrapper:
        return None
    return impls[0].plugin


def offspring_scratch(n_traits: int, genome_size: int) -> tuple:
    """Where a compiled GA event leaves its two offspring for the birth log:
    ``(genome, traits, hidden, parents, replaced ids, replaced fitness)``."""
    return (np.empty((2, genome_size)), np.empty((n_traits, 2)), np.empty(2, dtype=np.int64),
            np.empty((2, 2), dtype=np.int64), np.empty(2, dtype=np.int64), np.empty(2))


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
        self.born = offspring_scratch(n_traits, genome_size)


def fused_settings(pm, params, n_traits: int, genome_size: int) -> FusedSettings | None:
    """The fused step's settings if every stage it covers is its built-in plugin, else None."""
    plugins = {hook: serving(pm, hook) for hook in REPEATS}
    if any(type(plugins[hook]) not in classes for hook, classes in REPEATS.items()):
        return None
    mutation = plugins["ncs_mutate"]
    assert isinstance(mutation, SelfAdaptiveMutation)
    return FusedSettings(params, mutation, plugins["ncs_construct"], n_traits, genome_size)


#: stage hook -> the built-in plugin classes of the accuracy-based NCS that the compiled moves repeat
#: (:mod:`.moves`; its GA draws its parents itself, so any parent selection goes with it)
XCS_REPEATS: dict[str, tuple[type, ...]] = {
    **SHARED,
    "ncs_select_action": (XCSPredictionArray,),
    "ncs_reinforce": (XCSReinforcement,),
    "ncs_discover": (XCSGeneticAlgorithm,),
    "ncs_select_deletion": (XCSDeletion,),
}


class AccuracySettings:
    """What the compiled moves of the accuracy-based NCS read besides the
    rule-base: the four plugins' parameters as one array, the rows of their
    traits, scratch for one GA event's offspring, and the reinforcement
    plugin, which keeps the reward [A]-1 was paid (``last_reward``) between steps."""

    def __init__(self, plugins: dict, index: dict, genome_size: int):
        x = xcs_kernels
        select, credit, ga = plugins["ncs_select_action"], plugins["ncs_reinforce"], plugins["ncs_discover"]
        delete, mutation, construction = plugins["ncs_select_deletion"], plugins["ncs_mutate"], plugins["ncs_construct"]
        settings = np.empty(15)
        c, g, d = credit.params, ga.params, delete.params
        settings[[x.BETA, x.GAMMA, x.EPSILON0, x.ALPHA, x.NU]] = c.beta, c.gamma, c.epsilon0, c.alpha, c.nu
        settings[[x.THETA_GA, x.FITNESS_REDUCTION]] = g.theta_ga, g.fitness_reduction
        settings[x.ERROR_REDUCTION] = g.error_reduction
        settings[[x.THETA_DEL, x.DELTA, x.P_EXPLORE]] = d.theta_del, d.delta, select.params.p_explore
        settings[[x.RATE_MAX, x.STEP]] = mutation.params.rate_max, mutation.params.step
        constructs = isinstance(construction, SelfAdaptiveConstructivism)
        settings[[x.CONSTRUCT, x.CONSTRUCT_RATE_MAX]] = constructs, construction.params.rate_max if constructs else 1.0
        self.xcs = settings
        self.at = np.array([index[name] for name in ("prediction", "error", "accuracy", "experience", "as_size",
                                                     "time_stamp")], dtype=np.int64)
        self.reinforcement: XCSReinforcement = credit
        self.born = offspring_scratch(len(index), genome_size)


def accuracy_settings(pm, index: dict, genome_size: int) -> AccuracySettings | None:
    """The accuracy-based NCS's settings if every stage the compiled moves
    repeat is its built-in plugin (:data:`XCS_REPEATS`), else None."""
    plugins = {hook: serving(pm, hook) for hook in XCS_REPEATS}
    if any(type(plugins[hook]) not in classes for hook, classes in XCS_REPEATS.items()):
        return None
    return AccuracySettings(plugins, index, genome_size)


class FusedContinuation:
    """T-NCS's continuation at a sample in one compiled call
    (:func:`ncs_des.compiled.continuation.rbf_sample`): the action set's RBF
    pass, ``any_positive`` matching and the decision, where the three stages
    are their built-in plugins (see :func:`fused_continuation`)."""

    def __init__(self, learner, rbf: RBF, match: AnyPositiveMatch):
        layout, c = learner.pop.layout, continuation
        (n_hidden, n_in), n_out = layout.specs["centres"].shape, layout.specs["w_out"].shape[0]
        net = np.empty(7, dtype=np.int64)
        net[[c.CENTRES, c.SPREADS, c.W_OUT]] = [layout.slices[name].start for name in ("centres", "spreads", "w_out")]
        net[[c.H, c.N_IN, c.N_OUT, c.BIAS]] = n_hidden, n_in, n_out, int(rbf.params.bias)
        self.learner, self.net = learner, net
        self.n_actions, self.threshold = learner.n_actions, float(match.params.threshold)

    def __call__(self, ctx, x) -> bool:
        """The ``ncs_continue`` stage's answer for ``ctx`` at input ``x``, ``ctx`` changed as it would change it."""
        A = ctx.action_set
        if not len(A):
            return False
        learner = self.learner
        pop = learner.pop
        inputs = np.ascontiguousarray(x, dtype=np.float64).reshape(1, -1)
        return settle(ctx, *continuation.rbf_sample(pop.genome, pop.hidden, pop.fitness, A, inputs, self.net,
                                                    self.n_actions, self.threshold, float(learner.params.tau),
                                                    learner.stream))


def fused_continuation(learner) -> FusedContinuation | None:
    """The learner's :class:`FusedContinuation` if its continuation, representation and match
    stages are the built-in ``tncs``, ``rbf`` and ``any_positive`` (each alone, unwrapped), else None."""
    pm = learner.pm
    plugins = [serving(pm, hook) for hook in ("ncs_continue", "ncs_forward", "ncs_match")]
    if [type(p) for p in plugins] != [TNCSContinuation, RBF, AnyPositiveMatch]:
        return None
    rbf, match = plugins[1], plugins[2]
    assert isinstance(rbf, RBF) and isinstance(match, AnyPositiveMatch)
    return FusedContinuation(learner, rbf, match)
