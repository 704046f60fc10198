"""The compiled kernels (ncs_des.compiled) against numpy, and the fused step against the stages one by one.

A compiled stage must give the bits its numpy original gave: the same random numbers drawn in the
same order, sums added in numpy's pairwise order, the same element-wise arithmetic.  Each kernel is
checked here against the numpy code it replaced (written out below as the oracle), on inputs
Hypothesis draws, and the fused step against a run whose stages are called one at a time.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ncs_des.compiled import bucket, constructivism, jit, mutation, roulette, sums, xcs
from ncs_des.compiled.stream import integers, random, standard_normal, stream_of
from ncs_des.plugins.hookspecs import hookimpl
from ncs_des.runs.build import execute

from conftest import make_loaded
from helpers import Records

seeds = st.integers(0, 2**63)
weights = st.lists(st.floats(0, 1e6, allow_nan=False) | st.just(0.0), min_size=1, max_size=300)


# ------------------------------------------------------------- the random stream
@settings(max_examples=40, deadline=None)
@given(seed=seeds, kinds=st.lists(st.sampled_from(["random", "normal", "int"]), min_size=1, max_size=60),
       n=st.integers(1, 2**32))
def test_draws_from_a_kernel_are_numpys_draws_in_the_same_stream(seed, kinds, n):
    compiled, plain = np.random.default_rng(seed), np.random.default_rng(seed)
    s = stream_of(compiled)
    for i, kind in enumerate(kinds):
        if i % 3 == 2:  # numpy's own calls on the compiled generator in between: one state
            assert compiled.random() == plain.random()
        elif kind == "random":
            assert random(s) == plain.random()
        elif kind == "normal":
            assert standard_normal(s) == plain.standard_normal()
        else:
            assert integers(s, n) == plain.integers(0, n)
    assert compiled.bit_generator.state == plain.bit_generator.state


def test_a_million_normals_take_every_branch_of_the_ziggurat():
    """The tail (idx 0) and wedge branches are rare: a million draws reach both, and match numpy."""
    import numba

    @numba.njit
    def normals(s, n):
        out = np.empty(n)
        for i in range(n):
            out[i] = standard_normal(s)
        return out

    compiled, plain = np.random.default_rng(11), np.random.default_rng(11)
    drawn = normals(stream_of(compiled), 1_000_000)
    assert np.array_equal(drawn, plain.standard_normal(1_000_000))
    assert np.abs(drawn).max() > 3.6  # past the ziggurat's base strip (r = 3.654): the tail branch ran


def test_a_restored_state_is_the_state_the_kernels_draw_from():
    rng = np.random.default_rng(3)
    s = stream_of(rng)
    saved = rng.bit_generator.state
    first = [random(s) for _ in range(5)]
    rng.bit_generator.state = saved  # as Learner.restore does: in place, the addresses stay right
    assert [random(s) for _ in range(5)] == first


# ------------------------------------------------------------- sums and wheels
@settings(max_examples=60, deadline=None)
@given(values=st.lists(st.floats(-1e300, 1e300, allow_nan=False), max_size=1200),
       scale=st.sampled_from([1e-300, 1e-5, 1.0, 1e5]))
def test_total_is_numpys_pairwise_sum_bit_for_bit(values, scale):
    a = np.array(values, dtype=np.float64) * scale
    assert sums.total(a) == a.sum() or (np.isnan(a.sum()) and np.isnan(sums.total(a)))


@pytest.mark.parametrize("n", [0, 1, 7, 8, 9, 127, 128, 129, 255, 256, 1000, 4099])
def test_total_at_the_block_edges(n):
    a = np.random.default_rng(n).random(n) * 1e3
    assert sums.total(a) == a.sum()


def numpy_wheel(w, rng, n):  # selection.roulette before it was compiled
    cum = np.add.accumulate(w)
    if not cum[-1] > 0:
        return rng.integers(0, len(w), n)
    if n == 1:
        i = int(cum.searchsorted(rng.random() * cum[-1], side="right"))
        return np.array([min(i, len(cum) - 1)])
    idx = cum.searchsorted(rng.random(n) * cum[-1], side="right")
    return np.minimum(idx, len(cum) - 1)


@settings(max_examples=60, deadline=None)
@given(w=weights, n=st.integers(1, 4), seed=seeds)
def test_the_wheel_is_the_numpy_wheel(w, n, seed):
    a = np.array(w)
    compiled, plain = np.random.default_rng(seed), np.random.default_rng(seed)
    assert np.array_equal(roulette.wheel(a, n, stream_of(compiled)), numpy_wheel(a, plain, n))
    assert compiled.random() == plain.random()


def test_the_wheel_draws_by_hand():
    """Weights 1, 0, 3: cumulative 1, 1, 4; u * 4 below 1 picks 0, from 1 on picks 2, never 1."""
    cum = np.array([1.0, 1.0, 4.0])
    assert [roulette.pick(cum, u) for u in (0.0, 0.99, 1.0, 3.99, 4.0)] == [0, 0, 2, 2, 2]


@settings(max_examples=40, deadline=None)
@given(f=st.lists(st.floats(0, 1e3) | st.just(0.0), min_size=2, max_size=200),
       incoming=st.lists(st.floats(0, 1e3), min_size=1, max_size=3), seed=seeds)
def test_victims_one_after_another_as_numpy_drew_them(f, incoming, seed):
    f, incoming = np.array(f), np.array(incoming)
    compiled, plain = np.random.default_rng(seed), np.random.default_rng(seed)
    with np.errstate(divide="ignore", over="ignore"):
        w = 1.0 / f
    w = w if np.isfinite(w.sum()) else 1.0 / np.maximum(f, roulette.TINY)
    assert np.array_equal(roulette.reciprocal(f), w)
    expected = []
    for arriving in 1.0 / np.maximum(incoming, roulette.TINY):
        cum = np.add.accumulate(w)
        expected.append(min(int(cum.searchsorted(plain.random() * cum[-1], side="right")), len(w) - 1))
        w[expected[-1]] = arriving
    assert roulette.victims(f, incoming, stream_of(compiled)).tolist() == expected


def test_action_selection_by_hand():
    """[M] advocates 0, 2, 2 with fitness 1, 2, 5: sums 1, 0, 7; exploit takes 2; explore draws u
    and takes 0 below 1/8, else 2."""
    actions, fit = np.array([0, 2, 2]), np.array([1.0, 2.0, 5.0])
    assert roulette.select_action(actions, fit, 3, False, stream_of(np.random.default_rng(0))) == 2
    rng = np.random.default_rng(5)
    u = np.random.default_rng(5).random()
    assert roulette.select_action(actions, fit, 3, True, stream_of(rng)) == (0 if u * 8 < 1 else 2)
    assert roulette.select_action(actions, np.zeros(3), 3, False, stream_of(rng)) == 0  # no fitness: [M]'s first


# ------------------------------------------------------------- reinforcement and mutation
def test_the_bucket_brigade_by_hand():
    """beta 0.5, gamma 0.8, tau 0.1, reward 100; f = 10, 20, 30, 40, 50; [M] = 0, 1, 2 with [A] = 0, 1;
    [A]-1 = 1, 4.  Bucket 0.5 * 30 = 15; [A]: f/2 + 0.5 * 100 / 2 -> 30, 35; [A]-1 gets 0.8 * 15 / 2 = 6
    each -> rule 1 41, rule 4 56; rule 2 taxed -> 27."""
    f = np.array([10.0, 20, 30, 40, 50])
    paid = bucket.pay_and_tax(f, np.array([0, 1]), np.array([1, 4]), np.array([0, 1, 2]),
                              np.array([True, True, False]), 0.5, 0.8, 100.0, 0.1)
    assert paid == 15.0
    assert f.tolist() == [30.0, 41.0, 27.0, 40.0, 56.0]


def numpy_mutation(genome, hidden, rate, connected, hidden_max, low, high, step, rng):  # mutate_genes before
    hit = rng.random(genome.shape) < rate[:, None]
    if hidden.min() < hidden_max:
        hit &= connected[hidden]
    where = hit.nonzero()
    noise = rng.standard_normal(len(where[0]))
    genome[where] = np.minimum(np.maximum(genome[where] + step * noise, low[where[1]]), high[where[1]])


@settings(max_examples=40, deadline=None)
@given(seed=seeds, k=st.integers(1, 4), size=st.integers(1, 40), hidden_max=st.integers(1, 4),
       step=st.sampled_from([1.0, 0.3]), bounded=st.booleans())
def test_mutation_is_the_numpy_mutation(seed, k, size, hidden_max, step, bounded):
    setup = np.random.default_rng(seed ^ 1)
    genome = setup.uniform(-1, 1, (k, size))
    hidden = setup.integers(0, hidden_max + 1, k)
    rate = setup.uniform(0, 1, k)
    node = setup.integers(-1, hidden_max, size)
    connected = np.array([node < h for h in range(hidden_max + 1)])
    edge = 1.0 if bounded else np.inf
    low, high = np.full(size, -edge), np.full(size, edge)
    expected = genome.copy()
    compiled, plain = np.random.default_rng(seed), np.random.default_rng(seed)
    numpy_mutation(expected, hidden, rate, connected, hidden_max, low, high, step, plain)
    mutation.mutate_genes(genome, hidden, rate, connected, hidden_max, low, high, step, stream_of(compiled))
    assert np.array_equal(genome, expected)
    rates, plain_rates = rate.copy(), np.minimum(rate * np.exp(plain.standard_normal(k)), 0.5)
    mutation.self_adapt(rates, 0.5, stream_of(compiled))
    assert np.array_equal(rates, plain_rates)


def numpy_construction(genome, hidden, psi, omega, node, low, high, hidden_max, rng):  # construct() before
    psi[:] = np.minimum(psi * np.exp(rng.standard_normal(len(psi))), 1.0)
    omega[:] = np.minimum(omega * np.exp(rng.standard_normal(len(omega))), 1.0)
    event, add = rng.random(len(hidden)) < psi, rng.random(len(hidden)) < omega
    if not event.any():
        return
    grow, shrink = event & add & (hidden < hidden_max), event & ~add & (hidden > 1)
    for i in np.flatnonzero(grow).tolist():
        cols = np.flatnonzero(node == hidden[i])
        genome[i, cols] = rng.uniform(low[cols], high[cols])
    hidden[grow] += 1
    hidden[shrink] -= 1


@settings(max_examples=40, deadline=None)
@given(seed=seeds, k=st.integers(1, 4), size=st.integers(1, 30), hidden_max=st.integers(1, 4))
def test_constructivism_is_the_numpy_constructivism(seed, k, size, hidden_max):
    setup = np.random.default_rng(seed ^ 2)
    genome, hidden = setup.uniform(-1, 1, (k, size)), setup.integers(1, hidden_max + 1, k)
    psi, omega = setup.uniform(0, 1, k), setup.uniform(0, 1, k)
    node, low = setup.integers(-1, hidden_max, size), setup.uniform(-2, 0, size)
    high = low + setup.uniform(0, 2, size)
    want = [a.copy() for a in (genome, hidden, psi, omega)]
    compiled, plain = np.random.default_rng(seed), np.random.default_rng(seed)
    numpy_construction(*want, node, low, high, hidden_max, plain)
    constructivism.construct(genome, hidden, psi, omega, node, low, high, hidden_max, 1.0, stream_of(compiled))
    for got, expected in zip((genome, hidden, psi, omega), want, strict=True):
        assert np.array_equal(got, expected)
    assert compiled.random() == plain.random()


def numpy_update(exp, pred, err, size, acc, fit, rows, payoff, beta, eps0, alpha, nu):  # update_set before
    exp[rows] += 1.0
    rate = np.where(exp[rows] < 1.0 / beta, 1.0 / exp[rows], beta)
    pred[rows] += rate * (payoff - pred[rows])
    err[rows] += rate * (np.abs(payoff - pred[rows]) - err[rows])
    size[rows] += rate * (len(rows) - size[rows])
    e = err[rows]
    with np.errstate(divide="ignore"):
        kappa = np.where(e < eps0, 1.0, alpha * (e / eps0) ** -nu)
    acc[rows] = kappa
    fit[rows] += beta * (kappa / kappa.sum() - fit[rows])


@settings(max_examples=40, deadline=None)
@given(seed=seeds, n=st.integers(1, 60), payoff=st.floats(-1e3, 1e3))
def test_the_xcs_set_update_is_the_numpy_update(seed, n, payoff):
    setup = np.random.default_rng(seed)
    traits = [setup.uniform(0, 30, 80) for _ in range(6)]
    traits[0] = setup.integers(0, 12, 80).astype(float)  # experience: either side of 1 / beta
    rows = setup.choice(80, n, replace=False)
    want = [t.copy() for t in traits]
    numpy_update(*want, rows, payoff, 0.2, 10.0, 0.1, 5.0)
    xcs.update_set(*traits, rows, payoff, 0.2, 10.0, 0.1, 5.0)
    for got, expected in zip(traits, want, strict=True):
        assert np.array_equal(got, expected)


def test_the_prediction_array_by_hand():
    """[M] = rules 0, 1, 2 advocating 1, 1, 0; p = 10, 20, 30; F = 1, 3, 0: PA(1) = (10 + 60) / 4 = 17.5,
    PA(0) the plain mean 30 (its fitness sums to 0), PA(2) NaN; the best is action 0."""
    pa = xcs.prediction_array(np.array([10.0, 20, 30]), np.array([1.0, 3, 0]), np.array([0, 1, 2]),
                              np.array([1, 1, 0]), 3)
    assert pa[:2].tolist() == [30.0, 17.5] and np.isnan(pa[2])
    assert xcs.best_of(pa) == (0, 30.0)


# ------------------------------------------------------------- the fused step
class WrappedSelection:
    """A wrapper on the action-selection hook that changes nothing: the learner must then call the
    stages one by one (a wrapper sees every call), and learn exactly what the fused step learns."""

    name = "wrapped-selection"

    @hookimpl(wrapper=True)
    def ncs_select_action(self, learner, ctx):
        return (yield)


@pytest.mark.parametrize("construction", ["none", "self_adaptive_constructivism"])
def test_the_fused_step_learns_what_the_stages_learn_one_by_one(construction):
    loaded = make_loaded(learner={"population": 200, "plugins": {"constructivism": construction}},
                         run={"trials": 300, "max_steps_per_trial": 200})
    _, fused, _ = execute(loaded, 0, [])
    _, staged, _ = execute(loaded, 0, [WrappedSelection()])
    assert fused.fused is not None and staged.fused is None
    assert fused.ga_events > 100 and fused.step_count == staged.step_count
    for key, value in fused.pop.state().items():
        assert np.array_equal(value, staged.pop.state()[key]), key
    assert fused.rng.bit_generator.state == staged.rng.bit_generator.state
    assert np.array_equal(fused.births.drain(), staged.births.drain())


def test_a_plugin_other_than_the_built_in_turns_the_fused_step_off(build):
    from ncs_des.learner.fused import fused_settings
    from ncs_des.plugins.builtin.selection import RouletteActionSelection

    class Mine(RouletteActionSelection):  # a subclass is not the built-in: it may change anything
        name = "mine"

    _, pm, learner = build()
    assert learner.fused is not None
    size = learner.pop.layout.size
    assert fused_settings(pm, learner.params, 4, size) is not None
    builtin = pm.get_plugin("roulette")
    pm.unregister(builtin)
    mine = Mine.__new__(Mine)
    mine.__dict__.update(builtin.__dict__)
    pm.register(mine, name="roulette")
    assert fused_settings(pm, learner.params, 4, size) is None
    _, _, wrapped = build(observers=[WrappedSelection()])
    assert wrapped.fused is None


# ------------------------------------------------------------- the cache
def test_the_cache_is_dropped_when_any_source_changes(tmp_path, monkeypatch):
    (tmp_path / "a.py").write_text("x = 1\n")
    cache = tmp_path / "__pycache__"
    monkeypatch.setattr(jit, "HERE", tmp_path)
    monkeypatch.setattr(jit, "CACHE", cache)
    monkeypatch.setattr(jit, "STAMP", cache / "numba-sources.sha256")
    jit.drop_stale_cache()
    (cache / "a.f-1.py311.nbi").write_text("index")
    jit.drop_stale_cache()  # same sources: kept
    assert (cache / "a.f-1.py311.nbi").exists()
    (tmp_path / "b.py").write_text("y = 2\n")  # another module of the package changed
    jit.drop_stale_cache()
    assert not (cache / "a.f-1.py311.nbi").exists()


# ------------------------------------------------------------- edges the compiled paths must take
def test_empty_sets_and_zero_weights_draw_as_numpy_does():
    compiled, plain = np.random.default_rng(21), np.random.default_rng(21)
    s = stream_of(compiled)
    empty = np.empty(0, dtype=np.int64)
    assert roulette.select_action(empty, np.empty(0), 4, True, s) == plain.integers(0, 4)  # no [M]: any action
    assert np.array_equal(roulette.wheel(np.zeros(5), 3, s), plain.integers(0, 5, 3))  # no fitness: uniform
    actions = np.array([2, 0, 2])
    assert roulette.select_action(actions, np.zeros(3), 4, True, s) == actions[plain.integers(0, 3)]
    f = np.array([1.0, 2.0])
    assert bucket.pay_and_tax(f, empty, empty, empty, np.empty(0, dtype=np.bool_), 0.2, 0.7, 100.0, 0.1) == 0.0
    assert f.tolist() == [1.0, 2.0]  # an empty [A] pays and earns nothing
    assert compiled.bit_generator.state == plain.bit_generator.state


def test_zero_fitness_is_the_likeliest_victim_not_a_division_error():
    f = np.array([5.0, 0.0, 5.0])
    w = roulette.reciprocal(f)
    assert w[1] == 1.0 / roulette.TINY and w[0] == 0.2  # 1/0 floored at TINY: finite weights
    assert roulette.victims(f, np.array([1.0]), stream_of(np.random.default_rng(0))).tolist() == [1]


def test_the_smallest_rule_base_runs_the_fused_step():
    """Two rules (a scenario's least): both offspring of a GA event can overwrite the same row."""
    loaded = make_loaded(learner={"population": 2, "hidden": 1, "hidden_max": 1},
                         run={"trials": 20, "max_steps_per_trial": 30})
    _, fused, _ = execute(loaded, 0, [])
    _, staged, _ = execute(loaded, 0, [WrappedSelection()])
    assert fused.fused is not None and fused.ga_events > 0
    for key, value in fused.pop.state().items():
        assert np.array_equal(value, staged.pop.state()[key]), key


def test_mutation_keeps_genes_within_their_bounds():
    rng = np.random.default_rng(4)
    genome = rng.uniform(-1, 1, (3, 50))
    low, high = np.full(50, -0.5), np.full(50, 0.25)
    mutation.mutate_genes(genome, np.array([4, 4, 4]), np.ones(3), np.ones((5, 50), dtype=bool), 4, low, high, 10.0,
                          stream_of(rng))  # every gene hit by a step of s.d. 10
    assert genome.min() == -0.5 and genome.max() == 0.25


@settings(max_examples=40, deadline=None)
@given(acts=st.lists(st.integers(-1, 8), max_size=300))
def test_the_match_set_is_numpys(acts):
    from ncs_des.compiled.matching import match_set

    a = np.array(acts, dtype=np.int64)
    rows, actions = match_set(a)
    assert np.array_equal(rows, (a >= 0).nonzero()[0]) and np.array_equal(actions, a[a >= 0])


# ------------------------------------------------------------- the forward passes
def fma_sum(w, x) -> float:
    """A weighted sum as the forward kernels state it: one rounding per term, in index order
    (each product and sum exact in fractions, then rounded: a fused multiply-add)."""
    from fractions import Fraction

    s = 0.0
    for a, b in zip(w, x, strict=True):
        s = float(Fraction(a) * Fraction(b) + Fraction(s))
    return s


def test_an_mlp_rule_by_hand():
    """One rule, two inputs, two hidden nodes (one connected), two outputs."""
    from ncs_des.compiled import forward

    w_hidden = np.array([[[0.5, -1.0, 0.25], [9.0, 9.0, 9.0]]])  # node 0: 0.5 x0 - x1 + 0.25; node 1 disconnected
    w_out = np.array([[[2.0, 7.0, -0.5], [-1.0, 3.0, 0.0]]])
    x = np.array([[1.0, 0.5]])
    out = forward.mlp(w_hidden, w_out, np.array([1]), x, True)
    h = 1.0 / (1.0 + np.exp(-(0.5 - 0.5 + 0.25)))
    assert out.shape == (1, 2, 1)
    assert out[0, :, 0] == pytest.approx([1 / (1 + np.exp(-(2.0 * h - 0.5))), 1 / (1 + np.exp(h))], abs=1e-15)
    # no bias: the last column ignored
    h0 = 1.0 / (1.0 + np.exp(0.0))
    assert forward.mlp(w_hidden, w_out, np.array([1]), x, False)[0, 0, 0] == 1 / (1 + np.exp(-2.0 * h0))


def test_an_rbf_rule_by_hand():
    from ncs_des.compiled import forward

    centres = np.array([[[1.0, 2.0], [0.0, 0.0]]])
    spreads = np.array([[0.5, 1.0]])
    w_out = np.array([[[2.0, -1.0, 0.5]]])
    x = np.array([[1.5, 2.0], [0.0, 0.0]])
    out = forward.rbf(centres, spreads, w_out, np.array([2]), x, True)
    for u, (a, b) in enumerate(((np.exp(-0.25 / 0.5), np.exp(-6.25 / 2.0)), (np.exp(-5.0 / 0.5), 1.0))):
        assert out[0, 0, u] == pytest.approx(2.0 * a - b + 0.5, abs=1e-15)
    one = forward.rbf(centres, spreads, w_out, np.array([1]), x, False)  # node 1 disconnected, no bias
    assert one[0, 0, 0] == pytest.approx(2.0 * np.exp(-0.5), abs=1e-15)


@settings(max_examples=40, deadline=None)
@given(seed=seeds, k=st.integers(1, 30), H=st.integers(1, 5), n_in=st.integers(1, 20), n_out=st.integers(1, 9),
       U=st.integers(1, 6), bias=st.booleans())
def test_the_forward_passes_sum_in_the_stated_order_for_one_input_as_for_many(seed, k, H, n_in, n_out, U, bias):
    """Every output is the chain of fused multiply-adds in index order (checked in exact
    fractions), and a rule's answer to an input is the same alone as in a batch."""
    from ncs_des.compiled import forward

    g = np.random.default_rng(seed)
    hidden = g.integers(0, H + 1, k)
    w_hidden, w_out = g.uniform(-1, 1, (k, H, n_in + 1)), g.uniform(-1, 1, (k, n_out, H + 1))
    x = g.uniform(0, 1, (U, n_in))
    out = forward.mlp(w_hidden, w_out, hidden, x, bias)
    centres, spreads = g.uniform(0, 1, (k, H, n_in)), g.uniform(0.2, 1, (k, H))
    rbf = forward.rbf(centres, spreads, w_out, hidden, x, bias)
    for u in range(U):
        assert np.array_equal(forward.mlp(w_hidden, w_out, hidden, x[u:u + 1], bias)[:, :, 0], out[:, :, u])
        assert np.array_equal(forward.rbf(centres, spreads, w_out, hidden, x[u:u + 1], bias)[:, :, 0], rbf[:, :, u])
    r, o, u = g.integers(k), g.integers(n_out), g.integers(U)
    n = hidden[r]
    pre = [fma_sum(w_hidden[r, j, :n_in], x[u]) + (w_hidden[r, j, n_in] if bias else 0.0) for j in range(n)]
    h = [1.0 / (np.exp(-p) + 1.0) for p in pre]
    s = fma_sum(w_out[r, o, :n], h) + (w_out[r, o, H] if bias else 0.0)
    assert out[r, o, u] == 1.0 / (np.exp(-s) + 1.0)
    d2 = [float(np.sum((centres[r, j] - x[u]) ** 2)) for j in range(n)]  # numpy's pairwise sum of the squares
    phi = [np.exp(-d2[j] / (2.0 * (spreads[r, j] * spreads[r, j]))) for j in range(n)]
    assert rbf[r, o, u] == fma_sum(w_out[r, o, :n], phi) + (w_out[r, o, H] if bias else 0.0)


@settings(max_examples=60, deadline=None)
@given(seed=seeds, k=st.integers(1, 20), H=st.integers(1, 5), n_in=st.integers(1, 12), U=st.integers(1, 4))
def test_every_rbf_activation_is_exp_of_numpys_sum_of_squares(seed, k, H, n_in, U):
    """Each Gaussian, read through an identity output layer (node o to output o, no bias), is
    ``exp(-np.sum((c - x) ** 2) / (2 s^2))`` exactly: under 8 inputs the pass sums the squares in
    one chain, from 8 on in numpy's blocks, and both are numpy's sum bit for bit."""
    from ncs_des.compiled import forward

    g = np.random.default_rng(seed)
    hidden = g.integers(0, H + 1, k)
    centres, spreads = g.uniform(-2, 2, (k, H, n_in)), g.uniform(0.05, 1, (k, H))
    w_out = np.zeros((k, H, H + 1))
    w_out[:, np.arange(H), np.arange(H)] = 1.0
    x = g.uniform(-2, 2, (U, n_in))
    out = forward.rbf(centres, spreads, w_out, hidden, x, False)
    for r in range(k):
        for j in range(H):
            for u in range(U):
                expected = np.exp(-np.sum((centres[r, j] - x[u]) ** 2) / (2.0 * (spreads[r, j] * spreads[r, j])))
                assert out[r, j, u] == (expected if j < hidden[r] else 0.0)


def test_the_forward_passes_of_an_empty_rule_base():
    from ncs_des.compiled import forward

    x = np.zeros((3, 4))
    none = np.zeros(0, dtype=np.int64)
    assert forward.mlp(np.zeros((0, 2, 5)), np.zeros((0, 3, 3)), none, x, True).shape == (0, 3, 3)
    assert forward.rbf(np.zeros((0, 2, 4)), np.zeros((0, 2)), np.zeros((0, 3, 3)), np.zeros(0, dtype=np.int64),
                       x, True).shape == (0, 3, 3)


# ------------------------------------------------------------- matching
def numpy_extra_node(outputs, theta):
    """The numpy ``extra_node`` the kernel replaced (the oracle)."""
    best = np.argmax(outputs, axis=-1)
    miss = best == outputs.shape[-1] - 1
    if theta > 0:
        miss |= outputs.max(axis=-1) <= theta
    return np.where(miss, -1, best)


def numpy_any_positive(outputs, controls, theta):
    if controls:
        outputs = outputs[..., : outputs.shape[-1] - controls]
    return np.where(outputs.max(axis=-1) > theta, np.argmax(outputs, axis=-1), -1)


# coarse values, so that ties (and ties with the threshold) are common; NaN now and then
coarse = st.sampled_from([-1.0, -0.5, -0.0, 0.0, 0.1, 0.25, 0.5, 1.0, np.nan])


@settings(max_examples=80, deadline=None)
@given(U=st.integers(1, 3), k=st.integers(0, 12), n_out=st.integers(1, 6), controls=st.integers(0, 2),
       theta=st.sampled_from([0.0, 0.1, 0.5]), data=st.data())
def test_the_match_stages_are_numpys_argmax_and_max_ties_and_nan_included(U, k, n_out, controls, theta, data):
    from ncs_des.compiled import matching

    outputs = np.array(data.draw(st.lists(coarse, min_size=U * k * (n_out + controls),
                                          max_size=U * k * (n_out + controls)))).reshape(U, k, n_out + controls)
    view = np.ascontiguousarray(outputs.transpose(1, 2, 0)).transpose(2, 0, 1)  # the forward pass's layout
    for x in (outputs, view):
        got = matching.extra_node(x, theta)
        assert got.dtype == np.int64 and np.array_equal(got, numpy_extra_node(x, theta))
        assert np.array_equal(matching.any_positive(x, n_out, theta), numpy_any_positive(x, controls, theta))


def test_the_match_stages_by_hand():
    from ncs_des.compiled import matching

    outputs = np.array([[[0.2, 0.7, 0.1], [0.3, 0.3, 0.3], [0.1, 0.2, 0.9], [0.05, 0.04, 0.0]]])
    # extra_node: the last node highest is a miss; an exact tie goes to the lowest index
    assert matching.extra_node(outputs, 0.0).tolist() == [[1, 0, -1, 0]]
    assert matching.extra_node(outputs, 0.1).tolist() == [[1, 0, -1, -1]]  # 0.05 is not above 0.1
    # any_positive on the first two outputs (the third a control)
    assert matching.any_positive(outputs, 2, 0.1).tolist() == [[1, 0, 1, -1]]


# ------------------------------------------------------------- T-NCS continuation
def numpy_continue_or_drop(f, A, acts, n_actions, tau, rng):
    """The numpy decision the kernel replaced (the oracle): (continue?, action, set)."""
    from ncs_des.plugins.builtin.selection import roulette

    still = acts >= 0
    if not still.any():
        return False, None, A
    if not still.all():
        if not still[roulette(f[A], rng)[0]]:
            return False, None, A[~still]
        if tau:
            f[A[~still]] *= 1.0 - tau
        A, acts = A[still], acts[still]
    sums = np.bincount(acts, weights=f[A], minlength=n_actions)
    best = int(np.argmax(sums))
    same = acts == best
    if not same.all():
        if tau:
            f[A[~same]] *= 1.0 - tau
        A = A[same]
    return True, best, A


@settings(max_examples=80, deadline=None)
@given(seed=seeds, size=st.integers(1, 30), n_actions=st.integers(1, 4), tau=st.sampled_from([0.0, 0.1]),
       data=st.data())
def test_the_tncs_continuation_is_the_numpy_one_draw_for_draw(seed, size, n_actions, tau, data):
    from ncs_des.compiled import continuation

    g = np.random.default_rng(seed)
    f = g.choice([0.0, 1.0, 2.5, 20.0], 40)  # ties and zero fitness are common
    A = np.sort(g.choice(40, size, replace=False)).astype(np.int64)
    acts = np.array(data.draw(st.lists(st.integers(-1, n_actions - 1), min_size=size, max_size=size)), dtype=np.int64)
    f1, f2 = f.copy(), f.copy()
    r1, r2 = np.random.default_rng(seed + 1), np.random.default_rng(seed + 1)
    keep, best, kept = numpy_continue_or_drop(f1, A, acts, n_actions, tau, r1)
    answer, action, got = continuation.decide(f2, A, acts, n_actions, tau, stream_of(r2))
    assert (answer == continuation.CONTINUE) is keep and np.array_equal(got, kept) and np.array_equal(f1, f2)
    assert (answer == continuation.DROP) is (not keep and kept is A)
    if keep:
        assert action == best
    assert r1.random() == r2.random()  # the same draws, the stream left in the same state


# ------------------------------------------------------------- T-NCS's continuation, fused
class WrappedContinuation:
    """A wrapper on the continuation hook that changes nothing: the learner then calls the stage."""

    name = "wrapped-continuation"

    @hookimpl(wrapper=True)
    def ncs_continue(self, learner, ctx, x):
        return (yield)


@pytest.mark.parametrize("scenario", ["phototaxis", "phototaxis-continuous"])
def test_the_fused_continuation_decides_what_the_stage_decides(scenario):
    """The arena's continuation at every sample as one compiled call (the action set's RBF pass,
    any_positive matching, the decision) against the stages: the same records, rule-base and streams."""
    from pathlib import Path

    from ncs_des.config.loading import load

    loaded = load(Path(f"scenarios/{scenario}.toml"), ["run.trials=12", "run.runs=1", "run.exploit_trials=2"])
    fused, staged = Records(), Records()
    _, a, _ = execute(loaded, 0, [fused])
    _, b, _ = execute(loaded, 0, [staged, WrappedContinuation()])
    assert a.compiled_continuation is not None and b.compiled_continuation is None
    assert sum(r["samples"] for r in fused.rows) > 100 and sum(r["drops"] for r in fused.rows) > 0
    for x, y in zip(fused.rows, staged.rows, strict=True):
        assert x.keys() == y.keys() and all(np.array_equal(x[k], y[k]) for k in x), x["trial"]
    for key, value in a.pop.state().items():
        assert np.array_equal(value, b.pop.state()[key]), key
    assert a.rng.bit_generator.state == b.rng.bit_generator.state
