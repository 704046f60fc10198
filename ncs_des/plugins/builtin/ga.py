"""The ZCS genetic algorithm (paper section 2), panmictic and without crossover.

With probability ``ga_rate`` per step (not in the exploit phase):
1. two parents by the parent-selection stage (fitness roulette);
2. two offspring, each a copy of one parent; each parent gives half its
   fitness to its offspring (a parent picked twice halves twice);
3. each offspring goes through the mutation stage, then constructivism;
4. each offspring in turn overwrites a rule chosen by the deletion stage
   (roulette on 1/f, so the first offspring can be the second's victim).
"""

from __future__ import annotations

from ..base import Plugin
from ..hookspecs import hookimpl


def reproduce(learner, n_offspring: int = 2) -> None:
    """One GA invocation: select, copy with fitness donation, vary, replace."""
    pop = learner.pop
    f = pop.fitness
    parents = learner.stages.select_parents(learner=learner, n=n_offspring)
    batch = pop.take(parents)
    for j, row in enumerate(parents.tolist()):
        f[row] *= 0.5
        batch.fitness[j] = f[row]
    learner.stages.mutate(learner=learner, batch=batch)
    learner.stages.construct(learner=learner, batch=batch)
    learner.replace(batch, "ga")


class ZCSGeneticAlgorithm(Plugin[None]):
    """Discovery ``zcs_ga``: ``reproduce`` with probability ``ga_rate`` each step."""

    name = "zcs_ga"

    @hookimpl
    def ncs_discover(self, learner, ctx):
        if ctx.trial_end or learner.rng.random() >= learner.params.ga_rate:
            return 0
        reproduce(learner, 2)
        return 1
