"""Covering (paper section 2): when [M] is empty or weak, make a rule that matches.

Trigger: [M] is empty, or its summed fitness is below ``phi`` times the mean
fitness of the rule-base.  The new rule is random but must match the input:
candidates are drawn in batches of ``cover_batch`` fresh random rules until
one matches (at most ``cover_max_tries`` candidates).  It gets the population
mean fitness and overwrites a rule chosen by the deletion stage.

``random_matching`` draws the candidates as at initialisation.  On real-valued
inputs in several dimensions (the arena with its six inputs) a specific RBF
rule seeded at random can miss an input thousands of times in a row, so
``centred_random`` draws the same random rules but places one connected hidden
node's centre (chosen at random) on the input -- the RBF counterpart of
covering in interval-based classifier systems, whose new condition is built
around the input.  Its Gaussian then answers 1 there, and the rule matches
whenever one of that node's output weights clears the matching threshold.
"""

from __future__ import annotations

import numpy as np

from ..errors import NcsError
from .hookspecs import hookimpl
from .selection import match_fitness


class CoverError(NcsError):
    """No random rule matched the input within ``cover_max_tries`` candidates."""


def centred_rules(learner, x, n):
    """``n`` fresh random rules, each with one connected hidden node centred on ``x``."""
    cand = learner.new_rules(n)
    centres = cand.genes.get("centres")
    if centres is None:
        raise CoverError("covering 'centred_random' needs rules with RBF centres (representation = \"rbf\")")
    node = learner.rng.integers(0, cand.hidden)
    centres[np.arange(n), node, :] = x
    return cand


def matching_random_rule(learner, x, draw=None):
    """A fresh random rule (a one-rule batch) that matches input ``x``;
    ``draw(learner, x, n)`` makes the candidates (default: fresh random rules)."""
    p = learner.params
    tried = 0
    while tried < p.cover_max_tries:
        n = min(p.cover_batch, p.cover_max_tries - tried)
        cand = learner.new_rules(n) if draw is None else draw(learner, x, n)
        acts = learner.advocacy_of(cand.genes, cand.hidden, x[None, :])[0]
        hits = np.flatnonzero(acts >= 0)
        if len(hits):
            return cand.select(hits[:1])
        tried += n
    raise CoverError(
        f"covering: no random rule matched the input in {p.cover_max_tries} tries "
        f"(raise learner.cover_max_tries or check the representation's seeding)"
    )


def cover(learner, ctx, draw=None):
    """The covering stage: a matching rule when [M] is empty or weak."""
    f = learner.pop.fitness
    mean = f.sum() / len(f)
    if len(ctx.match) and match_fitness(learner, ctx).sum() >= learner.params.phi * mean:
        return None
    rule = matching_random_rule(learner, ctx.x, draw)
    rule.fitness[:] = mean
    return learner.replace(rule)


class RandomMatchingCover:
    """Covering ``random_matching``."""

    name = "random_matching"

    @hookimpl
    def ncs_cover(self, learner, ctx):
        return cover(learner, ctx)


class CentredRandomCover:
    """Covering ``centred_random``: as ``random_matching``, with a Gaussian centred on the input."""

    name = "centred_random"

    @hookimpl
    def ncs_cover(self, learner, ctx):
        return cover(learner, ctx, centred_rules)
