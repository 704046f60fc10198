"""Gradient-descent RBF rules (``zcs_rbf_gradient``, ``tncs_rbf_gradient``): one step on a known rule by
hand and against finite differences, the payoffs a trial's sets are settled with, and learning rate 0
is the bucket brigade bit for bit."""

from __future__ import annotations

from math import exp
from pathlib import Path

import numpy as np
import pytest

from ncs_des.kernel.outcomes import Outcome, StepContext
from ncs_des.plugins.builtin.gradient import GradientParams, ZCSRBFGradient, advocated_gradient

from helpers import assert_identical, cli

REPO = Path(__file__).resolve().parents[1]
RBF = {"population": 10, "hidden": 2, "hidden_max": 2, "plugins": {"representation": "rbf"}}


def rbf_learner(build, **learner):
    _, _, lrn = build(learner={**RBF, **learner}, params={"rbf": {"bias": False}, "extra_node": {"threshold": 0.1}})
    return lrn


def set_rule(learner, row, centres, spreads, w_out):
    g = learner.pop.genes
    g["centres"][row], g["spreads"][row], g["w_out"][row] = centres, spreads, w_out


def test_one_step_on_a_known_rule(build):
    """x = 0 (16 inputs); node 0 centred on x (phi 1), node 1 one unit away along input 3 with spread 1
    (phi e^-0.5).  Advocated action 2, w_2 = (0.5, -0.2); learning rate 0.2, delta 0.5: each gene moves by
    0.1 x its derivative.  d o/d w_2h = phi_h; d o/d c_1,3 = w_21 phi_1 (x_3 - c_1,3) / s^2 = 0.2 e^-0.5;
    d o/d s_1 = w_21 phi_1 d^2 / s^3 = -0.2 e^-0.5; node 0 (d = 0) has no centre or spread gradient."""
    learner = rbf_learner(build)
    x = np.zeros(16)
    c = np.zeros((2, 16))
    c[1, 3] = 1.0
    w = np.full((9, 3), 0.3)
    w[2, :2] = (0.5, -0.2)
    set_rule(learner, 4, c, (0.7, 1.0), w)
    before = learner.pop.genome.copy()
    ids = learner.pop.ids.copy()
    plugin = ZCSRBFGradient(GradientParams(learning_rate=0.2, centres_and_spreads=True, max_step=1.0))
    plugin.step(learner, np.array([4]), x, 2, 0.5)
    g = learner.pop.genes
    e = exp(-0.5)
    want_w = w.copy()
    want_w[2, :2] += (0.1, 0.1 * e)
    assert g["w_out"][4] == pytest.approx(want_w, abs=1e-15)
    want_c = c.copy()
    want_c[1, 3] += 0.1 * 0.2 * e
    assert g["centres"][4] == pytest.approx(want_c, abs=1e-15)
    assert g["spreads"][4] == pytest.approx([0.7, 1.0 - 0.1 * 0.2 * e], abs=1e-15)
    others = np.arange(10) != 4
    assert (learner.pop.genome[others] == before[others]).all() and (learner.pop.ids == ids).all()


def test_the_gradient_is_the_forward_pass_derivative(build):
    """Against central finite differences of the representation's own forward pass, on random rules with
    one of their two hidden nodes disconnected (no gradient through it)."""
    learner = rbf_learner(build)
    rng = np.random.default_rng(3)
    pop = learner.pop
    pop.genome[:] = rng.uniform(0.2, 1.0, pop.genome.shape)
    pop.hidden[:] = [2, 1] * 5
    x = rng.uniform(0, 1, 16)
    action, rows = 5, np.arange(10)
    grads = advocated_gradient(pop.genes_of(rows), pop.hidden[rows], x, action, True)

    def out(genes):
        return learner.stages.forward(learner=learner, genes=genes, hidden=pop.hidden[rows], inputs=x[None])[0][
            :, action
        ]

    for name in ("w_out", "centres", "spreads"):
        numeric = np.zeros_like(grads[name])
        for idx in np.ndindex(grads[name].shape[1:]):
            up, down = pop.genes_of(rows), pop.genes_of(rows)
            up[name][(slice(None), *idx)] += 1e-6
            down[name][(slice(None), *idx)] -= 1e-6
            numeric[(slice(None), *idx)] = (out(up) - out(down)) / 2e-6
        assert grads[name] == pytest.approx(numeric, abs=1e-7), name
    assert (grads["spreads"][1::2, 1] == 0).all() and (grads["w_out"][1::2, action, 1] == 0).all()


def test_a_step_is_clipped_and_the_match_cache_follows(build):
    """max_step 0.05 caps a 0.1 move; weight bounds [-1, 1] cap the result; the cached answer on x is the new one."""
    learner = rbf_learner(build)
    x = np.zeros(16)
    for row in range(10):  # nothing matches x but rule 0 (silent Gaussians)
        set_rule(learner, row, np.ones((2, 16)), (0.1, 0.1), np.zeros((9, 3)))
    w = np.zeros((9, 3))
    w[1, 0], w[8, 0] = 0.98, 0.5  # advocates action 1 (0.98 > the extra node's 0.5)
    set_rule(learner, 0, np.zeros((2, 16)), (1.0, 1.0), w)
    learner.cache.clear()
    assert learner.cache.lookup(x)[1].tolist() == [1]
    plugin = ZCSRBFGradient(GradientParams(learning_rate=1.0, max_step=0.05))
    plugin.step(learner, np.array([0]), x, 1, 0.1)
    assert learner.pop.genes["w_out"][0, 1, 0] == pytest.approx(1.0)  # 0.98 + 0.05, clipped to 1
    plugin.step(learner, np.array([0]), x, 1, -1.0)
    plugin.step(learner, np.array([0]), x, 1, -1.0)
    assert learner.pop.genes["w_out"][0, 1, 0] == pytest.approx(0.9)
    for _ in range(9):
        plugin.step(learner, np.array([0]), x, 1, -1.0)
    assert learner.pop.genes["w_out"][0, 1, 0] == pytest.approx(0.45)  # below the extra node's 0.5: no match
    assert learner.cache.lookup(x)[0].tolist() == []


def zcs_step(learner, plugin, rows, x, action, reward=0.0, done=False):
    ctx = StepContext(x, True, learner.step_count, 0, 0)
    ctx.match = ctx.action_set = np.array(rows)
    ctx.match_actions = np.full(len(rows), action, dtype=np.int64)
    ctx.in_action_set = np.ones(len(rows), dtype=bool)
    ctx.action = action
    ctx.outcome = Outcome(reward, done, 1)
    learner.prev_action_set = plugin.ncs_reinforce(learner, ctx)


def test_a_trial_settles_each_set_with_its_payoff(build):
    """beta 0.5, gamma 0.5, no tax, every fitness 10; every rule's node 0 is centred on x1, spread 1.
    A1 = {0, 1} on x1, action 3 (S 20); A2 = {2} on x2, action 1 (S 10); A3 = {3} on x2, action 0, reward 100,
    the trial's end (S 10).  A1 is settled at step 2 with P = 0.5 x 10, delta (5 - 20) / 20 = -0.75, at x1
    (phi 1); A2 at step 3 with P = 0.5 x 10, delta -0.5, at x2 (phi e^-0.5: one input differs); A3 at once
    with P = 100, delta 0.9.  Learning rate 0.1: w moves by 0.1 delta phi."""
    learner = rbf_learner(build, beta=0.5, gamma=0.5, tau=0.0)
    learner.pop.fitness[:] = 10.0
    x1, x2 = np.zeros(16), np.zeros(16)
    x2[7] = 1.0
    for row in range(10):
        set_rule(learner, row, np.zeros((2, 16)) + np.array([[0.0], [30.0]]), (1.0, 1.0), np.zeros((9, 3)))
    plugin = ZCSRBFGradient(GradientParams(learning_rate=0.1))
    w = learner.pop.genes["w_out"]
    zcs_step(learner, plugin, [0, 1], x1, 3)
    assert (w == 0).all()  # A1 is carried: its payoff is not known yet
    zcs_step(learner, plugin, [2], x2, 1)
    assert w[[0, 1], 3, 0].tolist() == pytest.approx([-0.075, -0.075]) and (w[[0, 1]][:, 3, 1] == 0).all()
    zcs_step(learner, plugin, [3], x2, 0, reward=100.0, done=True)
    assert w[2, 1, 0] == pytest.approx(0.1 * -0.5 * exp(-0.5))
    assert w[3, 0, 0] == pytest.approx(0.1 * 0.9 * exp(-0.5))
    assert np.count_nonzero(w) == 4 and plugin.pending is None and len(learner.prev_action_set) == 0


@pytest.mark.slow
def test_learning_rate_zero_is_the_bucket_brigade_bit_for_bit(tmp_path):
    quick = ("--set", "run.runs=1", "--set", "learner.population=60", "--no-progress")
    pairs = [("woods1-rbf", "woods1-rbf-gradient", "zcs_rbf_gradient", "run.trials=20"),
             ("phototaxis", "phototaxis-gradient", "tncs_rbf_gradient", "run.trials=4")]  # fmt: skip
    for plain, grad, plugin, trials in pairs:
        sets = (*quick, "--set", trials)
        assert cli(tmp_path, "run", REPO / "scenarios" / f"{plain}.toml", "-o", f"{plain}.h5", *sets).returncode == 0
        off = cli(tmp_path, "run", REPO / "scenarios" / f"{grad}.toml", "-o", f"{grad}-0.h5", *sets,
                  "--set", f"params.{plugin}.learning_rate=0")  # fmt: skip
        assert off.returncode == 0, off.stderr
        assert_identical(tmp_path / f"{plain}.h5", tmp_path / f"{grad}-0.h5")
    on = cli(
        tmp_path,
        "run",
        REPO / "scenarios" / "woods1-rbf-gradient.toml",
        "-o",
        "on.h5",
        *quick,
        "--set",
        "run.trials=20",
    )
    assert on.returncode == 0
    with pytest.raises(AssertionError):  # the steps change the rules: the histories part
        assert_identical(tmp_path / "woods1-rbf.h5", tmp_path / "on.h5")


def test_the_gradient_plugins_need_rbf_rules(tmp_path):
    bad = cli(tmp_path, "run", REPO / "scenarios" / "woods1.toml", "-o", "x.h5", "--no-progress",
              "--set", "learner.plugins.reinforce=zcs_rbf_gradient", "--set", "run.runs=1")  # fmt: skip
    assert bad.returncode != 0 and "Traceback" not in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1
    assert 'zcs_rbf_gradient' in bad.stderr and 'needs representation = "rbf"' in bad.stderr


@pytest.mark.parametrize(("base", "plugin", "plain"), [
    ("woods1-rbf", "zcs_rbf_gradient", "zcs_bucket_brigade"),
    ("phototaxis", "tncs_rbf_gradient", "tncs_semi_markov"),
])  # fmt: skip
def test_the_gradient_scenarios_differ_from_theirs_only_in_the_reinforcement(base, plugin, plain):
    from ncs_des.config.loading import load

    before = load(REPO / "scenarios" / f"{base}.toml").config.model_dump(mode="json")
    after = load(REPO / "scenarios" / f"{base}-gradient.toml").config.model_dump(mode="json")
    ours = after["params"].pop(plugin)
    theirs = before["params"].pop(plain, {})
    assert {k: v for k, v in ours.items() if k in theirs} == theirs
    assert ours["learning_rate"] == 0.1 and ours["centres_and_spreads"] is False
    assert before["learner"]["plugins"].pop("reinforce") == plain
    assert after["learner"]["plugins"].pop("reinforce") == plugin
    before.pop("title"), after.pop("title")
    assert before == after
