"""Covering (paper section 2): when [M] is empty or weak, make a rule that matches.

Trigger: [M] is empty, or its summed fitness is below ``phi`` times the mean
fitness of the rule-base.  The new rule is random but must match the input:
candidates are drawn in batches of ``cover_batch`` fresh random rules until
one matches (at most ``cover_max_tries`` candidates).  It gets the population
mean fitness and overwrites a rule chosen by the deletion stage.
"""

from __future__ import annotations

import numpy as np

from .hookspecs import hookimpl
from .selection import match_fitness


class CoverError(RuntimeError):
    """No random rule matched the input within ``cover_max_tries`` candidates."""


def matching_random_rule(learner, x):
    """A fresh random rule (a one-rule batch) that matches input ``x``."""
    p = learner.params
    tried = 0
    while tried < p.cover_max_tries:
        n = min(p.cover_batch, p.cover_max_tries - tried)
        cand = learner.new_rules(n)
        acts = learner.advocacy_of(cand.genes, cand.hidden, x[None, :])[0]
        hits = np.flatnonzero(acts >= 0)
        if len(hits):
            return cand.select(hits[:1])
        tried += n
    raise CoverError(
        f"covering: no random rule matched the input in {p.cover_max_tries} tries "
        f"(raise learner.cover_max_tries or check the representation's seeding)"
    )


class RandomMatchingCover:
    """Covering ``random_matching``."""

    name = "random_matching"

    @hookimpl
    def ncs_cover(self, learner, ctx):
        f = learner.pop.fitness
        mean = f.sum() / len(f)
        if len(ctx.match) and match_fitness(learner, ctx).sum() >= learner.params.phi * mean:
            return None
        rule = matching_random_rule(learner, ctx.x)
        rule.fitness[:] = mean
        return learner.replace(rule)
