"""The learner and its rule-base: ``learner`` (the stages' caller and the
bookkeeping they share), ``population`` (the rule-base as a struct of arrays)
and ``matchcache`` (the per-input cache of what every rule advocates)."""

from .learner import Learner
from .population import GeneLayout, GeneSpec, Population, RuleBatch

__all__ = ["GeneLayout", "GeneSpec", "Learner", "Population", "RuleBatch"]
