"""Matching: which rules respond to an input, and what each advocates.

``any_positive`` (T-NCS, paper section 8.1): one output per action; a rule
matches when any output is positive, and advocates the highest.  (On sigmoid
MLP outputs, which are always positive, every rule matches: use it with
linear outputs such as the RBF's.)

``extra_node`` (paper section 2, and the maze RBF of section 6): a rule has one
output per action plus an extra "not for me" node; it matches when the extra
node is *not* the highest activation, and advocates the action whose node is
highest.  Ties go to the lowest index (``argmax``), and the extra node is the
last output, so an exact tie with it counts as a match.

Both read ``learner.params.match_threshold`` (default 0, the paper's rules as
written): above 0, a rule also needs its advocated output to exceed it.  That
lets a rule whose hidden nodes are silent on an input *not* match it, which is
what RBF rules need to be specific (see ``ncs_des.plugins.rbf``).
"""

from __future__ import annotations

import numpy as np

from .hookspecs import hookimpl


class ExtraNodeMatch:
    """Matching ``extra_node``: ``n_actions + 1`` outputs, the last says "not for me"."""

    name = "extra_node"

    @hookimpl
    def ncs_n_outputs(self, params, n_actions):
        return n_actions + 1

    @hookimpl
    def ncs_match(self, learner, outputs):
        best = np.argmax(outputs, axis=-1)
        miss = best == outputs.shape[-1] - 1
        theta = learner.params.match_threshold
        if theta > 0:
            miss |= outputs.max(axis=-1) <= theta
        return np.where(miss, -1, best)


class AnyPositiveMatch:
    """Matching ``any_positive``: ``n_actions`` outputs; match if any is > 0."""

    name = "any_positive"

    @hookimpl
    def ncs_n_outputs(self, params, n_actions):
        return n_actions

    @hookimpl
    def ncs_match(self, learner, outputs):
        best = np.argmax(outputs, axis=-1)
        return np.where(outputs.max(axis=-1) > learner.params.match_threshold, best, -1)
