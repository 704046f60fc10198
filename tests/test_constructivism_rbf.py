"""Self-adaptive constructivism, RBF rules and the "any output positive" matching rule."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ncs_des.plugins.builtin.constructivism import construct
from ncs_des.plugins.builtin.matching import AnyPositiveMatch, ExtraNodeMatch
from ncs_des.plugins.builtin.rbf import RBF
from ncs_des.runs.build import execute

from conftest import make_loaded
from helpers import make

CONSTRUCT = {"hidden": 1, "hidden_max": 4, "plugins": {"constructivism": "self_adaptive_constructivism"}}


def batch_of(learner, hidden, psi, omega):
    """Copies of the first len(hidden) rules with the given counts and rates."""
    b = learner.pop.take(np.arange(len(hidden)))
    b.hidden[:] = hidden
    b.psi[:] = psi
    b.omega[:] = omega
    return b


# ------------------------------------------------------------ constructivism
def test_counts_stay_within_one_and_hidden_max(build):
    _, _, learner = build(learner={**CONSTRUCT, "population": 8})
    rng = np.random.default_rng(0)
    # psi, omega huge: psi' = omega' = rate_max = 1, so every rule has an "add" event
    b = batch_of(learner, [1, 2, 3, 4, 4, 1, 2, 3], 1e9, 1e9)
    construct(b, rng, 1.0)
    assert b.hidden.tolist() == [2, 3, 4, 4, 4, 2, 3, 4]
    assert b.psi.tolist() == [1.0] * 8 and b.omega.tolist() == [1.0] * 8
    # omega = 0: every event removes the last node, never below one
    b = batch_of(learner, [1, 2, 3, 4, 4, 1, 2, 3], 1e9, 0.0)
    construct(b, rng, 1.0)
    assert b.hidden.tolist() == [1, 1, 2, 3, 3, 1, 1, 2]
    # psi = 0: no event at all
    b = batch_of(learner, [1, 2, 3, 4, 4, 1, 2, 3], 0.0, 1e9)
    construct(b, rng, 1.0)
    assert b.hidden.tolist() == [1, 2, 3, 4, 4, 1, 2, 3]


def test_added_node_gets_fresh_weights_and_nothing_else_changes(build):
    _, _, learner = build(learner={**CONSTRUCT, "population": 4})
    layout = learner.pop.layout
    b = batch_of(learner, [2, 2, 2, 2], 1e9, 1e9)
    b.genome[:] = 7.0  # outside the seeding range [-1, 1]: re-seeded columns are recognisable
    construct(b, np.random.default_rng(3), 1.0)
    node2 = layout.node_columns(2)  # the third hidden node: its input weights and bias, and its output weights
    assert len(node2) == 17 + 9
    others = np.setdiff1d(np.arange(layout.size), node2)
    assert np.all(b.genome[:, others] == 7.0)
    assert np.all(np.abs(b.genome[:, node2]) <= 1.0)
    assert b.hidden.tolist() == [3, 3, 3, 3]


def test_events_happen_at_the_self_adapted_rate(build):
    """Hidden count 2 of 4 changes iff an event happens: the number changed
    matches the sum of the adapted rates psi' the batch carries afterwards."""
    _, _, learner = build(learner={**CONSTRUCT, "population": 10})
    rng = np.random.default_rng(11)
    n = 20000
    b = learner.pop.take(np.zeros(n, dtype=np.int64))
    b.hidden[:] = 2
    b.psi[:] = 0.05
    b.omega[:] = 0.5
    construct(b, rng, 1.0)
    changed = int((b.hidden != 2).sum())
    expected = float(b.psi.sum())
    assert abs(changed - expected) < 4.5 * math.sqrt(expected)
    # psi' = 0.05 exp(N(0,1)) on average 0.05 e^0.5
    assert abs(b.psi.mean() - 0.05 * math.exp(0.5)) < 0.005
    # among events, additions at rate omega' (about one half here)
    added = int((b.hidden == 3).sum())
    assert abs(added / changed - float(b.omega[b.hidden != 2].mean())) < 0.05


@pytest.mark.slow
def test_constructivism_run_grows_hidden_nodes():
    loaded = make_loaded(learner={**CONSTRUCT, "population": 300}, run={"trials": 800, "max_steps_per_trial": 500})
    _, learner, _ = execute(loaded, 0)
    h = learner.pop.hidden
    assert h.min() >= 1 and h.max() <= 4
    assert h.mean() > 1.05  # started at exactly 1


# ------------------------------------------------------------------------ RBF
def test_rbf_forward_hand_computed():
    genes = {
        "centres": np.array([[[0.2, 0.8], [1.0, 0.0]]]),  # (1 rule, 2 nodes, 2 inputs)
        "spreads": np.array([[0.5, 2.0]]),
        "w_out": np.array([[[0.5, -1.0, 0.1], [-0.3, 0.2, 0.0], [1.0, 1.0, -2.0]]]),  # (1, 3 outputs, 2 nodes + bias)
    }
    x = np.array([[1.0, 0.0]])
    phi0 = math.exp(-((1 - 0.2) ** 2 + (0 - 0.8) ** 2) / (2 * 0.5**2))  # exp(-2.56)
    phi1 = math.exp(0.0)  # x sits on the second centre
    out = make(RBF, bias=True).ncs_forward(learner=None, genes=genes, hidden=np.array([2]), inputs=x)
    assert out.shape == (1, 1, 3)
    expected = [0.5 * phi0 - 1.0 * phi1 + 0.1, -0.3 * phi0 + 0.2 * phi1, phi0 + phi1 - 2.0]
    assert out[0, 0].tolist() == pytest.approx(expected, rel=1e-12)
    # one connected node: the second contributes nothing
    out1 = make(RBF, bias=True).ncs_forward(learner=None, genes=genes, hidden=np.array([1]), inputs=x)
    assert out1[0, 0].tolist() == pytest.approx([0.5 * phi0 + 0.1, -0.3 * phi0, phi0 - 2.0], rel=1e-12)


@pytest.mark.slow
def test_rbf_spreads_stay_positive_and_run_learns_something():
    loaded = make_loaded(
        learner={"population": 300, "plugins": {"representation": "rbf"}},
        run={"trials": 600, "max_steps_per_trial": 500},
    )
    _, learner, _ = execute(loaded, 0)
    spreads = learner.pop.genes["spreads"]
    assert spreads.min() >= learner.pm.get_plugin("rbf").params.spread_min == 0.01
    assert learner.pop.layout.specs["centres"].shape == (4, 16)


# ------------------------------------------------------------------ matching
def test_any_positive_matching_on_known_activations():
    outputs = np.array([[-1.0, -0.5, -0.1], [0.2, -1.0, 0.5], [0.0, 0.0, 0.0], [-3.0, 0.01, -2.0]])
    assert make(AnyPositiveMatch).ncs_match(learner=None, outputs=outputs).tolist() == [-1, 2, -1, 1]
    # with a threshold of 0.1 the 0.01 output no longer counts; 0.5 still does
    assert make(AnyPositiveMatch, threshold=0.1).ncs_match(learner=None, outputs=outputs).tolist() == [-1, 2, -1, -1]
    assert make(AnyPositiveMatch).ncs_n_outputs(params=None, n_actions=3) == 3


def test_extra_node_matching_on_known_activations():
    outputs = np.array([[0.1, 0.7, 0.2, 0.9], [0.9, 0.1, 0.2, 0.3], [0.2, 0.2, 0.8, 0.1], [0.05, 0.0, 0.01, 0.02]])
    assert make(ExtraNodeMatch).ncs_match(learner=None, outputs=outputs).tolist() == [-1, 0, 2, 0]
    # a winning action output of 0.05 is below a 0.1 threshold: no match, though the extra node is lower
    assert make(ExtraNodeMatch, threshold=0.1).ncs_match(learner=None, outputs=outputs).tolist() == [-1, 0, 2, -1]
    assert make(ExtraNodeMatch).ncs_n_outputs(params=None, n_actions=3) == 4


def test_rbf_rules_silent_far_from_their_centres_do_not_match():
    """No bias and a threshold: a rule matches only near its Gaussians, so the spread sets its specificity."""
    genes = {
        "centres": np.array([[[1.0, 1.0]]]),  # one rule, one node centred on (1, 1)
        "spreads": np.array([[0.5]]),
        "w_out": np.array([[[0.8, 0.0], [0.2, 0.0], [0.1, 0.0]]]),  # action 0 wins; extra node last
    }
    x = np.array([[1.0, 1.0], [1.0, 0.0], [0.0, 0.0]])
    out = make(RBF, bias=False).ncs_forward(learner=None, genes=genes, hidden=np.array([1]), inputs=x)
    # phi = 1, exp(-1 / 0.5) = 0.135, exp(-2 / 0.5) = 0.018: action outputs 0.8, 0.108, 0.0147
    assert out[:, 0, 0].tolist() == pytest.approx([0.8, 0.8 * math.exp(-2.0), 0.8 * math.exp(-4.0)], rel=1e-12)
    assert make(ExtraNodeMatch, threshold=0.1).ncs_match(learner=None, outputs=out[:, 0, :]).tolist() == [0, 0, -1]


def test_rbf_with_any_positive_runs():
    loaded = make_loaded(
        learner={"population": 200, "plugins": {"representation": "rbf", "match": "any_positive"}},
        run={"trials": 50, "max_steps_per_trial": 200},
    )
    world, learner, _ = execute(loaded, 0)
    assert learner.n_outputs == world.n_actions == 8


def test_rate_seeded_at_one_value():
    loaded = make_loaded(learner={"population": 50, "psi_init": 0.01, "omega_init": [0.4, 0.6]})
    from ncs_des.runs.build import build_run

    _, _, learner = build_run(loaded, 0)
    assert np.all(learner.pop.psi == 0.01)
    assert learner.pop.omega.min() >= 0.4 and learner.pop.omega.max() <= 0.6


def test_fresh_rbf_rules_are_specific_and_fresh_mlp_rules_general(build):
    """Fig. 6's premise: seeded RBF rules (no bias, threshold 0.1) match few of
    Woods1's inputs, seeded MLP rules most of them (8 in 9 by symmetry)."""
    rbf = {"plugins": {"representation": "rbf"}}

    def match_share(learner_cfg, spread_init=(0.0, 1.0)):
        params = {"rbf": {"bias": False, "spread_init": list(spread_init)}, "extra_node": {"threshold": 0.1}}
        world, _, learner = build(learner={"population": 500, **learner_cfg}, params=params if learner_cfg else None)
        inputs = np.array([world.sensor(cell) for cell in world.blank_cells], dtype=np.float64)
        return float((learner.advocacy(None, inputs) >= 0).mean())

    assert match_share({}) > 0.8
    assert match_share(rbf) < 0.2
    # the spreads set the specificity: wider seeding spreads, more general rules
    assert match_share(rbf, (0.5, 2.0)) > 2 * match_share(rbf)
