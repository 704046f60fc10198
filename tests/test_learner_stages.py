"""The built-in NCS stages one at a time, against values worked out by hand.

Learners are built from a scenario (conftest ``build``) with small populations;
fitness, genes, [M], [A] and [A]-1 are then set by hand and the stage
callables (or the plugin methods) are called directly.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ncs_des.kernel.outcomes import Outcome, StepContext
from ncs_des.plugins.builtin.ga import ZCSGeneticAlgorithm, reproduce
from ncs_des.plugins.builtin.matching import ExtraNodeMatch
from ncs_des.plugins.builtin.mlp import MLP
from ncs_des.plugins.builtin.selection import (
    FitnessRouletteParents,
    InverseFitnessRouletteDeletion,
    RouletteActionSelection,
    roulette,
)

from helpers import make


def sig(z: float) -> float:
    return 1.0 / (1.0 + math.exp(-z))


def woods1_inputs(world) -> list:
    return [world.sensor(c) for c in world.blank_cells]


def ctx_of(match, actions, action=-1, x=None, explore=True) -> StepContext:
    ctx = StepContext(x, explore)
    ctx.match = np.asarray(match, dtype=np.int64)
    ctx.match_actions = np.asarray(actions, dtype=np.int64)
    ctx.action = action
    if action >= 0:
        ctx.in_action_set = ctx.match_actions == action
        ctx.action_set = ctx.match[ctx.in_action_set]
    return ctx


def fix_deletions(monkeypatch, learner, rows):
    """The deletion stage returns ``rows`` one call at a time (and fails past them)."""
    queue = list(rows)
    monkeypatch.setattr(
        learner.stages,
        "select_deletion",
        lambda learner, n, incoming: np.array([queue.pop(0) for _ in range(n)], dtype=np.int64),
    )


def fix_parents(monkeypatch, learner, rows):
    monkeypatch.setattr(learner.stages, "select_parents", lambda learner, n: np.array(rows[:n], dtype=np.int64))


def tolerance(p: float, n: int, sds: float = 4.5) -> float:
    return sds * math.sqrt(p * (1 - p) / n)


def assert_drawn_in_proportion(rows, weights) -> None:
    """Each index's share of the draws ``rows`` is its share of ``weights``, within sampling error."""
    n = len(rows)
    share = np.bincount(rows, minlength=len(weights)) / n
    for p, q in zip(share, weights / weights.sum(), strict=False):
        assert abs(p - q) < tolerance(q, n) + 1e-12


# ======================================================================= MLP
def test_mlp_layout_for_woods1(build):
    _, _, learner = build(learner={"population": 3})
    g = learner.pop.genes
    assert learner.n_outputs == 9  # 8 moves + the "not for me" node
    assert g["w_hidden"].shape == (3, 4, 17)  # 16 inputs + bias
    assert g["w_out"].shape == (3, 9, 5)  # 4 hidden + bias
    assert learner.pop.genome.shape == (3, 4 * 17 + 9 * 5)
    # seeded uniformly in [-1, 1], fitness f0 = 20, mu in [0, 1]
    assert np.all(np.abs(learner.pop.genome) <= 1.0)
    assert learner.pop.fitness.tolist() == [20.0, 20.0, 20.0]
    assert np.all((learner.pop.mu >= 0) & (learner.pop.mu <= 1))


def _tiny_genes():
    """One rule: 2 inputs, hidden_max 2, 3 outputs."""
    w_hidden = np.zeros((1, 2, 3))
    w_hidden[0, 0] = [0.5, -1.0, 0.25]  # node 0: z = 0.5*1 - 1*0.5 + 0.25 = 0.25
    w_hidden[0, 1] = [0.9, 0.9, 0.9]  # node 1: z = 0.9 + 0.45 + 0.9 = 2.25
    w_out = np.zeros((1, 3, 3))  # columns: node 0, node 1, bias
    w_out[0, 0] = [1.0, 0.7, -0.5]
    w_out[0, 1] = [-2.0, 0.3, 0.0]
    w_out[0, 2] = [0.5, -0.9, 0.1]
    return {"w_hidden": w_hidden, "w_out": w_out}


def test_mlp_forward_hand_computed_one_hidden_node():
    out = make(MLP).ncs_forward(learner=None, genes=_tiny_genes(), hidden=np.array([1]), inputs=np.array([[1.0, 0.5]]))
    assert out.shape == (1, 1, 3)  # (inputs, rules, outputs)
    h0 = sig(0.25)
    expected = [sig(1.0 * h0 - 0.5), sig(-2.0 * h0 + 0.0), sig(0.5 * h0 + 0.1)]
    np.testing.assert_allclose(out[0, 0], expected, rtol=1e-14)


def test_mlp_forward_hand_computed_two_hidden_nodes():
    out = make(MLP).ncs_forward(learner=None, genes=_tiny_genes(), hidden=np.array([2]), inputs=np.array([[1.0, 0.5]]))
    h0, h1 = sig(0.25), sig(2.25)
    expected = [sig(h0 + 0.7 * h1 - 0.5), sig(-2.0 * h0 + 0.3 * h1), sig(0.5 * h0 - 0.9 * h1 + 0.1)]
    np.testing.assert_allclose(out[0, 0], expected, rtol=1e-14)


def test_mlp_disconnected_node_contributes_nothing():
    genes = _tiny_genes()
    x = np.array([[1.0, 0.5], [-0.3, 0.8]])
    before = make(MLP).ncs_forward(learner=None, genes=genes, hidden=np.array([1]), inputs=x)
    genes["w_hidden"][0, 1] = [-7.0, 3.0, 11.0]
    genes["w_out"][0, :, 1] = [5.0, -5.0, 9.0]
    after = make(MLP).ncs_forward(learner=None, genes=genes, hidden=np.array([1]), inputs=x)
    assert np.array_equal(before, after)
    # ...while with the node connected the same edit does change the outputs
    connected = make(MLP).ncs_forward(learner=None, genes=genes, hidden=np.array([2]), inputs=x)
    assert not np.allclose(connected, after)


def test_mlp_axis_order_many_rules_many_inputs():
    rng = np.random.default_rng(3)
    k, H, n_in, n_out = 3, 2, 4, 5
    genes = {"w_hidden": rng.uniform(-1, 1, (k, H, n_in + 1)), "w_out": rng.uniform(-1, 1, (k, n_out, H + 1))}
    hidden = np.array([2, 1, 2])
    inputs = rng.integers(0, 2, (6, n_in)).astype(float)
    out = make(MLP).ncs_forward(learner=None, genes=genes, hidden=hidden, inputs=inputs)
    assert out.shape == (6, k, n_out)
    for u in range(6):
        for r in range(k):
            wh, wo = genes["w_hidden"][r], genes["w_out"][r]
            h = [sig(sum(wh[j, i] * inputs[u, i] for i in range(n_in)) + wh[j, n_in]) if j < hidden[r] else 0.0
                 for j in range(H)]
            for o in range(n_out):
                assert out[u, r, o] == pytest.approx(sig(sum(wo[o, j] * h[j] for j in range(H)) + wo[o, H]), rel=1e-12)


def test_learner_hidden_nodes_beyond_count_do_not_change_advocacy(build):
    world, _, learner = build(learner={"population": 20, "hidden": 2, "hidden_max": 4})
    xs = np.array(woods1_inputs(world))
    out0 = learner.stages.forward(learner=learner, genes=learner.pop.genes, hidden=learner.pop.hidden, inputs=xs)
    layout = learner.pop.layout
    rng = np.random.default_rng(11)
    for j in (2, 3):
        cols = layout.node_columns(j)
        assert len(cols) == 17 + 9  # input weights + bias of node j, and its weight into each output
        learner.pop.genome[:, cols] = rng.uniform(-5, 5, (20, len(cols)))
    out1 = learner.stages.forward(learner=learner, genes=learner.pop.genes, hidden=learner.pop.hidden, inputs=xs)
    assert np.array_equal(out0, out1)
    learner.pop.genome[:, layout.node_columns(1)] += 0.5  # a connected node does matter
    out2 = learner.stages.forward(learner=learner, genes=learner.pop.genes, hidden=learner.pop.hidden, inputs=xs)
    assert not np.allclose(out1, out2)


def test_mlp_without_bias_ignores_bias_genes(build):
    world, _, learner = build(learner={"population": 5}, params={"mlp": {"bias": False}})
    xs = np.array(woods1_inputs(world))
    g = learner.pop.genes
    g["w_hidden"][:, :, -1] = 0.9
    g["w_out"][:, :, -1] = 0.9
    a = learner.stages.forward(learner=learner, genes=g, hidden=learner.pop.hidden, inputs=xs)
    g["w_hidden"][:, :, -1] = -0.4
    g["w_out"][:, :, -1] = -0.4
    b = learner.stages.forward(learner=learner, genes=g, hidden=learner.pop.hidden, inputs=xs)
    assert np.array_equal(a, b)


# ================================================================= matching
def test_extra_node_matching():
    outputs = np.array(
        [
            [[0.1, 0.9, 0.3, 0.5], [0.1, 0.2, 0.3, 0.9]],  # action 1; extra node highest -> -1
            [[0.6, 0.2, 0.7, 0.1], [0.4, 0.4, 0.1, 0.2]],  # action 2; tie 0/1 -> lowest index 0
            [[0.2, 0.1, 0.8, 0.8], [0.3, 0.3, 0.3, 0.3]],  # tie with extra -> match (2); all tie -> 0
        ]
    )
    acts = make(ExtraNodeMatch).ncs_match(learner=None, outputs=outputs)
    assert acts.tolist() == [[1, -1], [2, 0], [2, 0]]
    assert make(ExtraNodeMatch).ncs_n_outputs(params=None, n_actions=8) == 9


def test_advocacy_combines_forward_and_match(build):
    world, _, learner = build(learner={"population": 3, "hidden": 1, "hidden_max": 1})
    g = learner.pop.genes
    learner.pop.genome[:] = 0.0
    # outputs are sigmoid(bias) only: rule 0 -> action 4, rule 1 -> not for me, rule 2 -> action 0
    g["w_out"][0, 4, -1] = 1.0
    g["w_out"][1, 8, -1] = 1.0
    g["w_out"][2, :, -1] = [0.5, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.3]
    x = world.sensor((0, 0))
    assert learner.advocacy(None, x[None]).tolist() == [[4, -1, 0]]
    assert learner.advocacy(np.array([2, 0]), np.stack([x, x])).tolist() == [[0, 4], [0, 4]]


# ====================================================================== ZCS
F0 = [10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0, 100.0]


def _zcs_setup(build):
    _, _, learner = build(learner={"population": 10, "beta": 0.9, "gamma": 0.3, "tau": 0.1})
    learner.pop.fitness[:] = F0
    # [M] = 0..4; rows 0, 1, 3 advocate action 3 = [A]; 2 and 4 other actions
    ctx = ctx_of([0, 1, 2, 3, 4], [3, 3, 5, 3, 1], action=3)
    learner.prev_action_set = np.array([3, 6])  # row 3 in [A] and [A]-1; row 6 not in [M]
    return learner, ctx


def test_zcs_no_reward(build):
    learner, ctx = _zcs_setup(build)
    assert ctx.action_set.tolist() == [0, 1, 3]
    ctx.outcome = Outcome(0.0, False)
    carried = learner.stages.reinforce(learner=learner, ctx=ctx)
    # bucket = 0.9 * (10 + 20 + 40) = 63; [A] keeps 10 %; [A]-1 shares 0.3 * 63 = 18.9 -> 9.45 each
    expected = [1.0, 2.0, 27.0, 4.0 + 9.45, 45.0, 60.0, 70.0 + 9.45, 80.0, 90.0, 100.0]
    np.testing.assert_allclose(learner.pop.fitness, expected, rtol=1e-12)
    assert carried.tolist() == [0, 1, 3]  # the next [A]-1


def test_zcs_reward_and_done(build):
    learner, ctx = _zcs_setup(build)
    ctx.outcome = Outcome(1000.0, True)
    carried = learner.stages.reinforce(learner=learner, ctx=ctx)
    # as above, plus 0.9 * 1000 / 3 = 300 to each member of [A]
    expected = [301.0, 302.0, 27.0, 313.45, 45.0, 60.0, 79.45, 80.0, 90.0, 100.0]
    np.testing.assert_allclose(learner.pop.fitness, expected, rtol=1e-12)
    assert len(carried) == 0


def test_zcs_reward_without_done_keeps_action_set(build):
    learner, ctx = _zcs_setup(build)
    learner.prev_action_set = np.array([], dtype=np.int64)
    ctx.outcome = Outcome(100.0, False)
    carried = learner.stages.reinforce(learner=learner, ctx=ctx)
    # no [A]-1: the bucket is lost; reward 0.9 * 100 / 3 = 30 each
    expected = [31.0, 32.0, 27.0, 34.0, 45.0, 60.0, 70.0, 80.0, 90.0, 100.0]
    np.testing.assert_allclose(learner.pop.fitness, expected, rtol=1e-12)
    assert carried.tolist() == [0, 1, 3]


def test_zcs_two_steps_through_learn(build):
    """Two consecutive steps via Learner.learn (GA off): the second pays the first's [A]."""
    learner, ctx = _zcs_setup(build)
    learner.prev_action_set = np.array([], dtype=np.int64)
    ctx.explore = False  # exploit phase: no GA
    learner.learn(ctx, Outcome(0.0, False))
    # step 1: [A] = 0, 1, 3 keep 1, 2, 4; rows 2, 4 taxed to 27, 45
    np.testing.assert_allclose(learner.pop.fitness[:5], [1.0, 2.0, 27.0, 4.0, 45.0], rtol=1e-12)
    ctx2 = ctx_of([5, 6, 7], [0, 0, 2], action=0, explore=False)
    learner.learn(ctx2, Outcome(1000.0, True))
    # step 2: bucket = 0.9 * (60 + 70) = 117; 0.3 * 117 / 3 = 11.7 to rows 0, 1, 3;
    # rows 5, 6 keep 6, 7 and get 0.9 * 1000 / 2 = 450; row 7 taxed to 72
    expected = [12.7, 13.7, 27.0, 15.7, 45.0, 456.0, 457.0, 72.0, 90.0, 100.0]
    np.testing.assert_allclose(learner.pop.fitness, expected, rtol=1e-12)
    assert len(learner.prev_action_set) == 0
    assert learner.step_count == 2


# ================================================================= covering
def _never_match(learner):
    """Make every rule answer "not for me" to every input."""
    learner.pop.genome[:] = 0.0
    learner.pop.genes["w_out"][:, -1, -1] = 1.0  # extra node: sigmoid(1) > sigmoid(0)
    learner.cache.clear()


def test_cover_empty_match_set(build, monkeypatch):
    world, _, learner = build(learner={"population": 10})
    _never_match(learner)
    learner.pop.fitness[:] = [4.0, 8.0, 12.0, 16.0, 20.0, 24.0, 28.0, 32.0, 36.0, 40.0]  # mean 22
    x = world.sensor((0, 3))
    ctx = StepContext(x)
    ctx.match, ctx.match_actions = learner.cache.lookup(x)
    assert len(ctx.match) == 0
    fix_deletions(monkeypatch, learner, [6])
    next_id = learner.pop.next_id
    rows = learner.stages.cover(learner=learner, ctx=ctx)
    assert list(rows) == [6]
    assert learner.pop.fitness[6] == 22.0
    assert learner.advocacy(np.array([6]), x[None])[0, 0] >= 0
    assert learner.pop.ids[6] == next_id and learner.pop.parents[6].tolist() == [-1, -1]
    # the others are untouched, and [M] now holds the new rule (the cache saw the insertion)
    assert learner.pop.fitness[[0, 5, 7]].tolist() == [4.0, 24.0, 32.0]
    match, acts = learner.cache.lookup(x)
    assert match.tolist() == [6]
    assert acts[0] == learner.advocacy(np.array([6]), x[None])[0, 0]


def test_decide_covers_and_rebuilds_match_set(build):
    world, _, learner = build(learner={"population": 10})
    _never_match(learner)
    x = world.sensor((2, 4))
    ctx = learner.decide(x)
    assert learner.covers == 1 and ctx.covered == 1
    assert len(ctx.match) == 1
    assert ctx.match_actions.tolist() == learner.advocacy(ctx.match, x[None])[0].tolist()
    assert ctx.action == ctx.match_actions[0]  # the only advocated action
    assert ctx.action_set.tolist() == ctx.match.tolist()


def test_cover_weak_match_set(build, monkeypatch):
    world, _, learner = build(learner={"population": 10, "phi": 0.5})
    # total 40, mean 4, phi * mean = 2 > 1.5 = fitness of [M]
    learner.pop.fitness[:] = [1.0, 0.5] + [4.8125] * 8
    x = world.sensor((4, 2))
    ctx = ctx_of([0, 1], [2, 2], x=x)
    fix_deletions(monkeypatch, learner, [9])
    rows = learner.stages.cover(learner=learner, ctx=ctx)
    assert list(rows) == [9]
    assert learner.pop.fitness[9] == 4.0
    assert learner.pop.fitness[:2].tolist() == [1.0, 0.5]
    assert learner.advocacy(np.array([9]), x[None])[0, 0] >= 0


@pytest.mark.parametrize(
    "fitness",
    [
        [20.0] * 10,  # [M] = 40 against phi * mean = 10
        [1.0, 1.0] + [4.75] * 8,  # boundary: [M] = 2 = 0.5 * mean (4): not weak
    ],
)
def test_cover_strong_match_set_does_nothing(build, fitness):
    world, _, learner = build(learner={"population": 10, "phi": 0.5})
    learner.pop.fitness[:] = fitness
    genome, ids = learner.pop.genome.copy(), learner.pop.ids.copy()
    ctx = ctx_of([0, 1], [2, 2], x=world.sensor((4, 2)))
    rows = learner.stages.cover(learner=learner, ctx=ctx)
    assert rows is None or len(rows) == 0
    assert np.array_equal(learner.pop.genome, genome)
    assert np.array_equal(learner.pop.ids, ids)
    assert learner.pop.fitness.tolist() == fitness


# ======================================================================= GA
def _ga_learner(build, monkeypatch, parents, deletions):
    _, _, learner = build(learner={"population": 10})
    learner.pop.fitness[:] = F0
    learner.pop.mu[:] = 0.0  # no mutation: offspring genomes equal their parents'
    learner.step_count = 42
    fix_parents(monkeypatch, learner, parents)
    fix_deletions(monkeypatch, learner, deletions)
    return learner


def test_ga_fitness_donation_and_replacement(build, monkeypatch):
    learner = _ga_learner(build, monkeypatch, [2, 5], [7, 8])
    genome = learner.pop.genome.copy()
    ids = learner.pop.ids.copy()
    next_id = learner.pop.next_id
    reproduce(learner, 2)
    f = learner.pop.fitness
    # parents keep half (30 -> 15, 60 -> 30); offspring get the other half
    assert f.tolist() == [10.0, 20.0, 15.0, 40.0, 50.0, 30.0, 70.0, 15.0, 30.0, 100.0]
    assert np.array_equal(learner.pop.genome[7], genome[2])
    assert np.array_equal(learner.pop.genome[8], genome[5])
    assert learner.pop.ids[7] == next_id and learner.pop.ids[8] == next_id + 1
    assert learner.pop.parents[7].tolist() == [ids[2], -1]
    assert learner.pop.parents[8].tolist() == [ids[5], -1]
    assert learner.pop.birth[7] == 42 and learner.pop.birth[8] == 42
    assert learner.pop.mu[7] == 0.0 and learner.pop.mu[8] == 0.0
    unchanged = [0, 1, 3, 4, 6, 9]
    assert np.array_equal(learner.pop.ids[unchanged], ids[unchanged])


def test_ga_parent_chosen_twice_halves_twice(build, monkeypatch):
    learner = _ga_learner(build, monkeypatch, [3, 3], [0, 9])
    ids = learner.pop.ids.copy()
    reproduce(learner, 2)
    f = learner.pop.fitness
    # 40 -> first offspring 20 (parent 20) -> second offspring 10 (parent 10)
    assert f[3] == 10.0 and f[0] == 20.0 and f[9] == 10.0
    assert f[3] + f[0] + f[9] == 40.0  # fitness is conserved
    assert learner.pop.parents[0, 0] == ids[3] and learner.pop.parents[9, 0] == ids[3]


def test_ga_second_offspring_can_replace_the_first(build, monkeypatch):
    learner = _ga_learner(build, monkeypatch, [2, 5], [7, 7])
    ids = learner.pop.ids.copy()
    next_id = learner.pop.next_id
    learner.prev_action_set = np.array([7, 1])
    reproduce(learner, 2)
    assert learner.pop.fitness[7] == 30.0  # the second offspring (from row 5)
    assert learner.pop.parents[7, 0] == ids[5]
    assert learner.pop.ids[7] == next_id + 1
    assert learner.pop.next_id == next_id + 2
    # an overwritten rule is not paid for its predecessor's action
    assert learner.prev_action_set.tolist() == [1]


def test_ga_rate_and_trial_end(build):
    _, _, learner = build(learner={"population": 10, "ga_rate": 0.0})
    ids = learner.pop.ids.copy()
    ga = make(ZCSGeneticAlgorithm)
    ctx = ctx_of([], [])
    assert all(ga.ncs_discover(learner=learner, ctx=ctx) == 0 for _ in range(50))
    assert np.array_equal(learner.pop.ids, ids)
    _, _, learner = build(learner={"population": 10, "ga_rate": 1.0})
    n0 = learner.pop.next_id
    assert ga.ncs_discover(learner=learner, ctx=ctx) == 1
    assert learner.pop.next_id == n0 + 2
    ctx.trial_end = True
    assert ga.ncs_discover(learner=learner, ctx=ctx) == 0
    assert learner.pop.next_id == n0 + 2


def test_ga_many_events_keep_population_consistent(build):
    _, _, learner = build(learner={"population": 30, "ga_rate": 1.0})
    for _ in range(200):
        before = learner.pop.fitness.sum()
        reproduce(learner, 2)
        assert learner.pop.fitness.sum() <= before + 1e-9  # donation conserves, deletion removes
    assert len(np.unique(learner.pop.ids)) == 30
    assert learner.pop.next_id == 30 + 400
    assert np.all(np.abs(learner.pop.genome) <= 1.0)
    assert np.all(learner.pop.fitness > 0)


def test_deletion_roulette_on_inverse_fitness(build):
    _, _, learner = build(learner={"population": 10})
    f = np.array([1.0, 2.0, 4.0, 5.0, 10.0, 20.0, 20.0, 40.0, 50.0, 100.0])
    learner.pop.fitness[:] = f
    learner.rng = np.random.default_rng(12345)
    n = 20000
    rows = make(InverseFitnessRouletteDeletion).ncs_select_deletion(learner=learner, n=n, incoming=None)
    assert len(rows) == n
    assert_drawn_in_proportion(rows, 1.0 / f)  # 1/2.205 = 0.4535 for the weakest rule


def test_deletion_zero_fitness_is_likeliest_victim(build):
    _, _, learner = build(learner={"population": 10})
    learner.pop.fitness[:] = 20.0
    learner.pop.fitness[4] = 0.0
    learner.rng = np.random.default_rng(1)
    rows = learner.stages.select_deletion(learner=learner, n=2000, incoming=None)
    assert np.all(rows == 4)


def test_parent_roulette_on_fitness(build):
    _, _, learner = build(learner={"population": 10})
    f = np.array([0.0, 1.0, 2.0, 3.0, 4.0, 0.0, 10.0, 0.0, 0.0, 0.0])
    learner.pop.fitness[:] = f
    learner.rng = np.random.default_rng(99)
    n = 20000
    rows = make(FitnessRouletteParents).ncs_select_parents(learner=learner, n=n)
    assert (np.bincount(rows, minlength=10)[[0, 5, 7, 8, 9]] == 0).all()
    assert_drawn_in_proportion(rows, f)


# ================================================================= mutation
def _connected_mask(hidden, H=4, n_in=16, n_out=9):
    """Genome columns alive in a rule with ``hidden`` nodes, worked out from the MLP layout."""
    mh = np.zeros((H, n_in + 1), dtype=bool)
    mh[:hidden] = True
    mo = np.zeros((n_out, H + 1), dtype=bool)
    mo[:, :hidden] = True
    mo[:, H] = True  # output biases
    return np.concatenate([mh.ravel(), mo.ravel()])


def test_self_adaptive_mutation_replicates_the_draws(build):
    _, _, learner = build(learner={"population": 5, "hidden": 2, "hidden_max": 4})
    batch = learner.pop.take([0, 1, 2])
    batch.mu[:] = [0.2, 0.05, 0.9]
    g0 = batch.genome.copy()
    learner.rng = np.random.default_rng(2024)
    learner.stages.mutate(learner=learner, batch=batch)

    ref = np.random.default_rng(2024)
    z = ref.standard_normal(3)
    mu = [min(m * math.exp(zi), 1.0) for m, zi in zip([0.2, 0.05, 0.9], z, strict=True)]
    np.testing.assert_allclose(batch.mu, mu, rtol=1e-14)
    u = ref.random(g0.shape)
    alive = _connected_mask(2)
    hits = [(i, c) for i in range(3) for c in range(g0.shape[1]) if u[i, c] < mu[i] and alive[c]]
    steps = ref.standard_normal(len(hits))
    expected = g0.copy()
    for (i, c), s in zip(hits, steps, strict=True):
        expected[i, c] = min(1.0, max(-1.0, expected[i, c] + s))
    assert len(hits) > 10
    np.testing.assert_allclose(batch.genome, expected, rtol=0, atol=1e-15)


def test_mutation_rate_is_log_normal(build):
    """log(mu'/mu) is N(0, 1): checked on 4000 copies of one rule."""
    _, _, learner = build(learner={"population": 2})
    batch = learner.pop.take(np.zeros(4000, dtype=np.int64))
    batch.mu[:] = 1e-4  # far below rate_max: the cap never applies
    learner.rng = np.random.default_rng(5)
    learner.stages.mutate(learner=learner, batch=batch)
    z = np.log(batch.mu / 1e-4)
    assert abs(z.mean()) < 0.07
    assert abs(z.std() - 1.0) < 0.05


def test_mutation_rate_capped_at_rate_max(build):
    _, _, learner = build(learner={"population": 2}, params={"self_adaptive": {"rate_max": 0.3}})
    batch = learner.pop.take(np.zeros(500, dtype=np.int64))
    batch.mu[:] = 0.25
    learner.rng = np.random.default_rng(8)
    z = np.random.default_rng(8).standard_normal(500)
    learner.stages.mutate(learner=learner, batch=batch)
    assert batch.mu.max() == 0.3
    expected = [min(0.25 * math.exp(v), 0.3) for v in z]
    np.testing.assert_allclose(batch.mu, expected, rtol=1e-14)
    assert (batch.mu == 0.3).sum() == sum(v > math.log(0.3 / 0.25) for v in z)


def test_mutation_rate_zero_changes_nothing(build):
    _, _, learner = build(learner={"population": 4})
    batch = learner.pop.take([0, 1, 2, 3])
    batch.mu[:] = 0.0
    g0 = batch.genome.copy()
    for _ in range(20):
        learner.stages.mutate(learner=learner, batch=batch)
    assert np.array_equal(batch.genome, g0)
    assert batch.mu.tolist() == [0.0] * 4


def test_mutation_rate_one_changes_every_connected_gene_only(build):
    _, _, learner = build(learner={"population": 4, "hidden": 1, "hidden_max": 4})
    batch = learner.pop.take([0, 1, 2, 3])
    batch.genome[:] = 0.0
    batch.mu[:] = 1e9  # mu' = min(mu * exp(N), rate_max = 1) = 1 for any realistic draw
    learner.stages.mutate(learner=learner, batch=batch)
    assert batch.mu.tolist() == [1.0] * 4
    alive = _connected_mask(1)
    assert np.all(batch.genome[:, alive] != 0.0)
    assert np.all(batch.genome[:, ~alive] == 0.0)
    assert np.all(np.abs(batch.genome) <= 1.0)  # weight_bounds [-1, 1]
    assert np.any(np.abs(batch.genome) == 1.0)  # some N(0,1) steps were clipped


def test_mutation_unbounded_weights(build):
    _, _, learner = build(
        learner={"population": 4},
        params={"mlp": {"weight_bounds": [float("-inf"), float("inf")]}, "self_adaptive": {"step": 3.0}},
    )
    batch = learner.pop.take([0, 1, 2, 3])
    batch.genome[:] = 0.0
    batch.mu[:] = 1e9
    learner.stages.mutate(learner=learner, batch=batch)
    g = batch.genome
    assert np.all(g != 0.0)
    assert np.abs(g).max() > 3.0
    assert 2.0 < g.std() < 4.0  # steps are 3 * N(0, 1)


# =============================================================== match cache
@pytest.mark.parametrize("capacity", [256, 5, 0])
def test_match_cache_is_exact_after_many_insertions(build, capacity):
    world, _, learner = build(learner={"population": 40, "match_cache": capacity})
    xs = woods1_inputs(world)
    rng = np.random.default_rng(17)

    def check(x):
        rows, acts = learner.cache.lookup(x)
        fresh = learner.advocacy(None, x[None])[0]
        assert np.array_equal(rows, np.flatnonzero(fresh >= 0))
        assert np.array_equal(acts, fresh[rows])

    for x in xs:
        check(x)
    for i in range(300):
        reproduce(learner, 2)
        if i % 3 == 0:
            check(xs[int(rng.integers(len(xs)))])
        if i % 25 == 0:  # a covering insertion too
            x = xs[int(rng.integers(len(xs)))]
            ctx = ctx_of([], [], x=x)
            learner.stages.cover(learner=learner, ctx=ctx)
    for x in xs:
        check(x)


def test_match_cache_computes_each_input_once(build):
    world, _, learner = build(learner={"population": 20})
    xs = woods1_inputs(world)
    calls = []
    compute = learner.cache._compute
    learner.cache._compute = lambda rows, inputs: calls.append((rows, len(inputs))) or compute(rows, inputs)
    for _ in range(3):
        for x in xs:
            learner.cache.lookup(x)
    assert calls == [(None, 1)] * 16  # one whole-population pass per distinct input
    del calls[:]
    reproduce(learner, 2)
    learner.cache.lookup(xs[0])
    assert len(calls) == 1  # one batched pass over the replaced rows, for all 16 cached inputs
    rows, n = calls[0]
    assert n == 16 and 1 <= len(rows) <= 2


# ============================================================ roulette wheel
def test_roulette_never_draws_zero_weight_and_is_proportional():
    w = np.array([0.0, 1.0, 0.0, 3.0, 0.0, 0.5, 0.0])
    rng = np.random.default_rng(4)
    n = 40000
    idx = roulette(w, rng, n)
    counts = np.bincount(idx, minlength=len(w))
    assert counts[[0, 2, 4, 6]].tolist() == [0, 0, 0, 0]
    for i, q in ((1, 1 / 4.5), (3, 3 / 4.5), (5, 0.5 / 4.5)):
        assert abs(counts[i] / n - q) < tolerance(q, n)


def test_roulette_edges():
    rng = np.random.default_rng(0)
    assert np.all(roulette(np.array([0.0, 0.0, 7.0]), rng, 1000) == 2)  # leading zeros
    assert np.all(roulette(np.array([7.0, 0.0, 0.0]), rng, 1000) == 0)  # trailing zeros
    idx = roulette(np.zeros(4), rng, 8000)  # all zero: uniform
    counts = np.bincount(idx, minlength=4)
    assert np.all(np.abs(counts / 8000 - 0.25) < tolerance(0.25, 8000))


# ========================================================= action selection
def test_exploit_picks_largest_summed_fitness(build):
    _, _, learner = build(learner={"population": 10})
    learner.pop.fitness[:] = [10.0, 15.0, 10.0, 1.0, 5.0, 0, 0, 0, 0, 0]
    # action 2: 10 + 10 = 20; action 5: 15 + 1 = 16 (holds the single fittest rule); action 7: 5
    ctx = ctx_of([0, 1, 2, 3, 4], [2, 5, 2, 5, 7], explore=False)
    sel = make(RouletteActionSelection)
    assert all(sel.ncs_select_action(learner=learner, ctx=ctx) == 2 for _ in range(20))
    learner.pop.fitness[3] = 6.0  # action 5 now 21
    assert sel.ncs_select_action(learner=learner, ctx=ctx) == 5


def test_explore_only_advocated_actions_in_proportion(build):
    _, _, learner = build(learner={"population": 10})
    learner.pop.fitness[:] = [10.0, 15.0, 10.0, 1.0, 5.0, 99.0, 99.0, 99.0, 99.0, 99.0]
    ctx = ctx_of([0, 1, 2, 3, 4], [2, 5, 2, 5, 7], explore=True)
    learner.rng = np.random.default_rng(21)
    sel = make(RouletteActionSelection)
    n = 12000
    picks = np.array([sel.ncs_select_action(learner=learner, ctx=ctx) for _ in range(n)])
    assert set(picks.tolist()) == {2, 5, 7}
    for a, q in ((2, 20 / 41), (5, 16 / 41), (7, 5 / 41)):
        assert abs((picks == a).mean() - q) < tolerance(q, n)


def test_explore_with_last_action_unadvocated_and_zero_fitness_advocates(build):
    _, _, learner = build(learner={"population": 4})
    sel = make(RouletteActionSelection)
    learner.pop.fitness[:] = [3.0, 1.0, 0.0, 0.0]
    ctx = ctx_of([0, 1], [0, 1])  # actions 2..7 have no advocate
    picks = {sel.ncs_select_action(learner=learner, ctx=ctx) for _ in range(2000)}
    assert picks == {0, 1}
    ctx = ctx_of([2, 3], [6, 4])  # advocates with zero fitness: still only 4 or 6
    picks = {sel.ncs_select_action(learner=learner, ctx=ctx) for _ in range(500)}
    assert picks == {4, 6}
    ctx.explore = False
    assert sel.ncs_select_action(learner=learner, ctx=ctx) in (4, 6)


def test_decide_action_set_is_match_set_members_of_the_action(build):
    world, _, learner = build(learner={"population": 60})
    for cell in world.blank_cells:
        x = world.sensor(cell)
        ctx = learner.decide(x, explore=True)
        fresh = learner.advocacy(None, x[None])[0]
        assert ctx.action in set(fresh[ctx.match].tolist())
        assert ctx.action_set.tolist() == np.flatnonzero(fresh == ctx.action).tolist()


def test_sequential_deletion_sees_earlier_newcomers(build):
    """With ``incoming``, the second victim is drawn as if the first newcomer were in place."""
    _, _, learner = build(learner={"population": 10})
    learner.pop.fitness[:] = 1.0
    learner.pop.fitness[3] = 1e-12  # the all-but-certain first victim
    deletion = make(InverseFitnessRouletteDeletion)
    for seed in range(20):
        learner.rng = np.random.default_rng(seed)
        strong = learner.pop.take([0, 1])
        strong.fitness[:] = 1e12  # once in row 3, nearly never deleted again
        rows = deletion.ncs_select_deletion(learner=learner, n=2, incoming=strong)
        assert rows[0] == 3 and rows[1] != 3
        weak = learner.pop.take([0, 1])
        weak.fitness[:] = 1e-13  # the first newcomer is then the likeliest victim of the second draw
        rows = deletion.ncs_select_deletion(learner=learner, n=2, incoming=weak)
        assert rows.tolist() == [3, 3]
    assert learner.pop.fitness[3] == 1e-12  # drawing does not write the population
