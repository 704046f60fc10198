"""Matching: which rules respond to an input, and what each advocates.

``any_positive`` (T-NCS, paper section 8.1): one output per action; a rule
matches when any output is positive, and advocates the highest.  (On sigmoid
MLP outputs, which are always positive, every rule matches: use it with
linear outputs such as the RBF's.)  With ``controls`` > 0 the rules have that
many more outputs, real values for an action (a turn rate, read by the
``roulette_controls`` action selection), which matching ignores.

``extra_node`` (paper section 2, and the maze RBF of section 6): a rule has one
output per action plus an extra "not for me" node; it matches when the extra
node is *not* the highest activation, and advocates the action whose node is
highest.  Ties go to the lowest index (``argmax``), and the extra node is the
last output, so an exact tie with it counts as a match.

Both take a ``threshold`` (``[params.extra_node]``, ``[params.any_positive]``;
default 0, the paper's rules as written): above 0, a rule also needs its
advocated output to exceed it.  That
lets a rule whose hidden nodes are silent on an input *not* match it, which is
what RBF rules need to be specific (see ``ncs_des.plugins.builtin.rbf``).
"""

from __future__ import annotations

from pydantic import Field

from ...compiled import matching
from ...strict import Strict
from ..base import Plugin
from ..hookspecs import hookimpl


def along_last(kernel, outputs, *args):
    """``kernel`` (of ``(U, k, n)`` outputs) on outputs of any shape: the advocated
    actions along the last axis, shaped as the others (the hook's outputs are
    ``(U, k, n)``; a caller may pass one rule-base's ``(k, n)``)."""
    if outputs.ndim == 3:
        return kernel(outputs, *args)
    return kernel(outputs.reshape((-1, 1, outputs.shape[-1])), *args).reshape(outputs.shape[:-1])


class MatchParams(Strict):
    threshold: float = Field(
        0.0, ge=0, description="a rule matches only if its advocated output exceeds this (0: the paper's rule)"
    )


class ExtraNodeMatch(Plugin[MatchParams]):
    """Matching ``extra_node``: ``n_actions + 1`` outputs, the last says "not for me"."""

    name = "extra_node"
    Params = MatchParams

    @hookimpl
    def ncs_n_outputs(self, params, n_actions):
        return n_actions + 1

    @hookimpl
    def ncs_match(self, learner, outputs):
        return along_last(matching.extra_node, outputs, float(self.params.threshold))


class AnyPositiveParams(MatchParams):
    controls: int = Field(
        0, ge=0,
        description="outputs after the actions' that are controls (a turn rate), not actions: matching ignores them"
    )


class AnyPositiveMatch(Plugin[AnyPositiveParams]):
    """Matching ``any_positive``: ``n_actions`` outputs (then ``controls``
    more, which matching ignores); match if any action's is > 0."""

    name = "any_positive"
    Params = AnyPositiveParams

    @hookimpl
    def ncs_n_outputs(self, params, n_actions):
        return n_actions + self.params.controls

    @hookimpl
    def ncs_match(self, learner, outputs):
        n_actions = outputs.shape[-1] - self.params.controls
        return along_last(matching.any_positive, outputs, n_actions, float(self.params.threshold))
