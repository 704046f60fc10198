"""Covering (paper section 2): when [M] is empty or weak, make a rule that matches.

Trigger: [M] is empty, or its summed fitness is below ``phi`` times the mean
fitness of the rule-base.  The new rule is random but must match the input:
candidates are drawn in batches of ``batch`` fresh random rules until one
matches (at most ``max_tries`` candidates; both in ``[params.NAME]`` of the
covering plugin).  It gets the population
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

from collections.abc import Callable

import numpy as np
from pydantic import Field

from ...compiled import sums
from ...compiled.step import needs_cover
from ...errors import NcsError
from ...strict import Strict
from ..base import Plugin
from ..hookspecs import hookimpl


class CoverError(NcsError):
    """No random rule matched the input within ``max_tries`` candidates."""


class CoverParams(Strict):
    batch: int = Field(16, ge=1, description="random candidates drawn at once when covering")
    max_tries: int = Field(10000, ge=1, description="give up covering after this many candidates")


def centred_rules(learner, x, n):
    """``n`` fresh random rules, each with one connected hidden node centred on ``x``."""
    cand = learner.new_rules(n)
    centres = cand.genes.get("centres")
    if centres is None:
        raise CoverError("covering 'centred_random' needs rules with RBF centres (representation = \"rbf\")")
    node = learner.rng.integers(0, cand.hidden)
    centres[np.arange(n), node, :] = x
    return cand


def matching_random_rule(learner, x, p: CoverParams, draw=None, name: str = "random_matching"):
    """A fresh random rule (a one-rule batch) that matches input ``x``;
    ``draw(learner, x, n)`` makes the candidates (default: fresh random rules)."""
    tried = 0
    while tried < p.max_tries:
        n = min(p.batch, p.max_tries - tried)
        cand = learner.new_rules(n) if draw is None else draw(learner, x, n)
        acts = learner.advocacy_of(cand.genes, cand.hidden, x[None, :])[0]
        hits = np.flatnonzero(acts >= 0)
        if len(hits):
            return cand.select(hits[:1])
        tried += n
    raise CoverError(
        f"covering: no random rule matched the input in {p.max_tries} tries "
        f"(raise params.{name}.max_tries or check the representation's seeding)"
    )


class RandomMatchingCover(Plugin[CoverParams]):
    """Covering ``random_matching``: a matching rule when [M] is empty or weak."""

    name = "random_matching"
    Params = CoverParams

    #: how candidates are made: ``draw(learner, x, n)``, None for fresh random rules
    draw: Callable | None = None

    @hookimpl
    def ncs_cover(self, learner, ctx):
        f = learner.pop.fitness
        if not needs_cover(f, ctx.match, learner.params.phi):
            return None
        rule = matching_random_rule(learner, ctx.x, self.params, self.draw, self.name)
        rule.fitness[:] = sums.total(f) / len(f)
        return learner.replace(rule, "cover")


class CentredRandomCover(RandomMatchingCover):
    """Covering ``centred_random``: as ``random_matching``, with a Gaussian centred on the input."""

    name = "centred_random"
    draw = staticmethod(centred_rules)
