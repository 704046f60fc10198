"""The learner and its rule-base: ``learner`` (the stages' caller and the
bookkeeping they share), ``ncs_des.rulebase`` (the rule-base as a struct of arrays; ``population`` is its old path)
and ``matchcache`` (the per-input cache of what every rule advocates)."""

from ..rulebase import GeneLayout, GeneSpec, Population, RuleBatch
from .learner import Learner

__all__ = ["GeneLayout", "GeneSpec", "Learner", "Population", "RuleBatch"]
