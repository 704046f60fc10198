"""The accuracy-based NCS (ncs_des/plugins/builtin/xcs.py) on hand-computed cases, and the rule-trait
declaration (``ncs_rule_traits``) that carries its per-rule state."""

from __future__ import annotations

import numpy as np
import pytest

from ncs_des.errors import NcsError
from ncs_des.kernel.outcomes import Outcome, StepContext
from ncs_des.plugins.builtin.xcs import (
    DeletionParams,
    ReinforcementParams,
    deletion_votes,
    prediction_array,
    update_set,
)
from ncs_des.plugins.hookspecs import hookimpl

XCS = {
    "select_action": "xcs_prediction_array",
    "reinforce": "xcs_reinforcement",
    "discover": "xcs_ga",
    "delete": "xcs_deletion",
}


@pytest.fixture
def xcs(build):
    """A 10-rule learner with the four accuracy-based plugins."""
    _, pm, learner = build(learner={"population": 10, "f0": 0.01, "plugins": XCS})
    return pm, learner


def test_the_declared_traits_are_rows_of_the_rule_base_with_their_fresh_values(xcs):
    _, learner = xcs
    pop = learner.pop
    assert list(pop.declared) == ["prediction", "error", "accuracy", "experience", "as_size", "time_stamp"]
    assert pop.traits.shape == (10, 10) and pop.index["prediction"] == 4 and pop.index["time_stamp"] == 9
    assert pop.trait("prediction").tolist() == [10.0] * 10 and pop.trait("as_size").tolist() == [1.0] * 10
    assert pop.fitness.tolist() == [0.01] * 10
    pop.trait("prediction")[:] = np.arange(10.0)
    child = pop.take(np.array([7, 2]))
    assert child.trait("prediction").tolist() == [7.0, 2.0]  # an offspring starts with its parent's value
    assert learner.new_rules(3).trait("error").tolist() == [0.0] * 3
    state = pop.state()
    assert np.array_equal(state["traits/prediction"], np.arange(10.0))
    arrays, values = learner.checkpoint()
    pop.trait("prediction")[:] = -1.0
    learner.restore(arrays, values)
    assert pop.trait("prediction").tolist() == list(np.arange(10.0))


class Declares:
    def __init__(self, traits):
        self.traits = traits

    @hookimpl
    def ncs_rule_traits(self):
        return self.traits


@pytest.mark.parametrize(
    "traits, message",
    [
        ({"mu": 0.0}, "'mu' cannot name a trait"),
        ({"my trait": 0.0}, "'my trait' cannot name a trait"),
        ({"prediction": 1.0}, "trait 'prediction' is already declared by plugin 'xcs_reinforcement'"),
        ({"q": float("nan")}, "trait 'q' starts at nan, expected a finite number"),
        ({"q": "1"}, "trait 'q' starts at '1', expected a finite number"),
        ([("q", 1.0)], "returned list, expected a dict"),
    ],
)
def test_a_bad_trait_declaration_is_one_line_naming_the_plugin(build, traits, message):
    from ncs_des.config.loading import Loaded  # noqa: F401 - the fixture's scenario
    from ncs_des.learner.learner import declared_traits

    _, pm, learner = build(learner={"population": 10, "plugins": XCS})
    pm.register(Declares(traits), name="mine")
    with pytest.raises(NcsError, match=message):
        declared_traits(pm, learner.params)


def test_update_set_follows_butz_and_wilson_by_hand(xcs):
    """Rule 0: new (experience 0 -> 1, rate 1/1): p 10 -> 100, e 0 -> |100 - 100| = 0, as 1 -> 2, accurate.
    Rule 1: experience 9 -> 10 >= 1/beta = 5, rate beta = 0.2: p 50 -> 60, e 20 -> 20 + 0.2 (40 - 20) = 24,
    as 3 -> 2.8; k = 0.1 (24 / 10)^-5 = 0.0012558674125514406.  F += 0.2 (k / sum k - F):
    0.01 -> 0.01 + 0.2 (1 / 1.0012558674 - 0.01) = 0.20774914156242666, 0.5 -> 0.40025085843757335."""
    _, learner = xcs
    pop = learner.pop
    rows = np.array([0, 1])
    pop.trait("prediction")[rows] = [10.0, 50.0]
    pop.trait("error")[rows] = [0.0, 20.0]
    pop.trait("experience")[rows] = [0.0, 9.0]
    pop.trait("as_size")[rows] = [1.0, 3.0]
    pop.fitness[rows] = [0.01, 0.5]
    update_set(pop, rows, 100.0, ReinforcementParams())
    assert pop.trait("experience")[rows].tolist() == [1.0, 10.0]
    assert pop.trait("prediction")[rows].tolist() == [100.0, 60.0]
    assert pop.trait("error")[rows].tolist() == pytest.approx([0.0, 24.0], abs=1e-12)
    assert pop.trait("as_size")[rows].tolist() == pytest.approx([2.0, 2.8])
    assert pop.trait("accuracy")[rows].tolist() == pytest.approx([1.0, 0.0012558674125514406])
    assert pop.fitness[rows].tolist() == pytest.approx([0.20774914156242666, 0.40025085843757335])
    assert pop.fitness[2:].tolist() == [0.01] * 8  # only the set


def context(learner, match, actions, action, reward=0.0, done=False):
    ctx = StepContext(np.zeros(16), True, learner.step_count)
    ctx.match, ctx.match_actions = np.array(match), np.array(actions)
    ctx.action = action
    ctx.in_action_set = ctx.match_actions == action
    ctx.action_set = ctx.match[ctx.in_action_set]
    ctx.outcome = Outcome(reward, done, 1)
    return ctx


def test_prediction_array_weighs_predictions_by_fitness(xcs):
    """Action 0: (100 x 0.3 + 50 x 0.1) / 0.4 = 87.5; action 2: its one rule has fitness 0, so its plain
    prediction 30; the other actions are advocated by nobody (NaN)."""
    _, learner = xcs
    pop = learner.pop
    pop.trait("prediction")[[3, 4, 5]] = [100.0, 50.0, 30.0]
    pop.fitness[[3, 4, 5]] = [0.3, 0.1, 0.0]
    pa = prediction_array(learner, context(learner, [3, 4, 5], [0, 0, 2], 0))
    assert pa[0] == 87.5 and pa[2] == 30.0 and np.isnan(pa[[1, 3, 4, 5, 6, 7]]).all()
    learner.rng = np.random.default_rng(0)
    ctx = context(learner, [3, 4, 5], [0, 0, 2], -1)
    ctx.explore = False
    assert learner.stages.select_action(learner=learner, ctx=ctx) == 0  # exploit: the best


def test_reinforcement_credits_the_previous_set_with_the_discounted_best_prediction(xcs):
    """Step 1 (reward 5): nothing before it, [A] = {0, 1} carried.  Step 2: PA(now) best = 200 (rule 2), so
    [A]-1 is updated towards 5 + 0.71 x 200 = 147 (new rules: rate 1, so p = 147).  Step 3 ends the trial with
    reward 1000: [A]-1 = {2} towards 0 + 0.71 x PA(now) = 0.71 x 200, then [A] = {3} towards 1000."""
    _, learner = xcs
    pop = learner.pop
    pop.trait("prediction")[:4] = [10.0, 10.0, 200.0, 10.0]
    first = context(learner, [0, 1], [1, 1], 1, reward=5.0)
    learner.prev_action_set = learner.stages.reinforce(learner=learner, ctx=first)
    assert first.credited == () and learner.prev_action_set.tolist() == [0, 1]
    assert pop.trait("experience")[:2].tolist() == [0.0, 0.0]
    second = context(learner, [2], [4], 4)
    learner.prev_action_set = learner.stages.reinforce(learner=learner, ctx=second)
    assert [c.tolist() for c in second.credited] == [[0, 1]]
    assert pop.trait("prediction")[:2].tolist() == [147.0, 147.0] and learner.prev_action_set.tolist() == [2]
    third = context(learner, [2, 3], [4, 6], 6, reward=1000.0, done=True)
    carried = learner.stages.reinforce(learner=learner, ctx=third)
    assert len(carried) == 0 and [c.tolist() for c in third.credited] == [[2], [3]]
    assert pop.trait("prediction")[2] == pytest.approx(0.71 * 200.0) and pop.trait("prediction")[3] == 1000.0


def test_the_ga_runs_in_a_credited_set_only_when_it_is_due(xcs, monkeypatch):
    """theta_ga 25: at step 30 a set stamped at 0 and 10 (mean 25 steps ago) waits; stamped at 0 and 0 it
    breeds: both stamps become 30, and the two offspring copy their parents with fitness x 0.1, error x 0.25,
    experience 0 and stamp 30."""
    _, learner = xcs
    pop = learner.pop
    monkeypatch.setattr(learner.stages, "mutate", lambda learner, batch: None)
    monkeypatch.setattr(learner.stages, "select_deletion", lambda learner, n, incoming: np.array([8, 9]))
    learner.step_count = 30
    rows = np.array([1, 2])
    pop.trait("time_stamp")[rows] = [0.0, 10.0]
    ctx = context(learner, [1, 2], [0, 0], 0)
    ctx.credited = (rows,)
    assert learner.stages.discover(learner=learner, ctx=ctx) == 0
    assert pop.trait("time_stamp")[rows].tolist() == [0.0, 10.0]
    pop.trait("time_stamp")[rows] = 0.0
    pop.fitness[rows] = [0.4, 0.0]  # roulette on fitness: both offspring copy rule 1
    pop.trait("error")[rows] = [8.0, 3.0]
    pop.trait("experience")[rows] = [12.0, 4.0]
    ids = pop.ids.copy()
    assert learner.stages.discover(learner=learner, ctx=ctx) == 1
    assert pop.trait("time_stamp")[[1, 2, 8, 9]].tolist() == [30.0] * 4
    assert pop.parents[[8, 9], 0].tolist() == [ids[1], ids[1]]
    assert pop.fitness[[8, 9]].tolist() == pytest.approx([0.04, 0.04]) and pop.trait("error")[[8, 9]].tolist() == [
        2.0,
        2.0,
    ]
    assert pop.trait("experience")[[8, 9]].tolist() == [0.0, 0.0]


def test_deletion_votes_by_hand(xcs):
    """Mean fitness 0.2 (rules 0-9: 0.01, 0.5, then 0.18 ... ): a rule with experience 30 > 20 and fitness
    0.01 < 0.1 x mean votes as_size x mean / F = 2 x 0.2 / 0.01 = 40; the same rule inexperienced votes 2."""
    _, learner = xcs
    pop = learner.pop
    pop.fitness[:] = [0.01, 0.5] + [0.18625] * 8  # mean 0.2
    size, exp = np.full(10, 2.0), np.zeros(10)
    exp[0] = 30.0
    votes = deletion_votes(pop, pop.fitness, size, exp, DeletionParams())
    assert pop.fitness.mean() == pytest.approx(0.2)
    assert votes[0] == pytest.approx(40.0) and votes[1:].tolist() == [2.0] * 9


@pytest.mark.slow
def test_a_short_accuracy_based_run_records_its_traits(tmp_path):
    """The scenario runs; the snapshots hold the declared traits, ``rules`` shows them, and the history is
    self-described and seeded (two runs give the same datasets)."""
    from pathlib import Path

    from ncs_des import analysis as an
    from ncs_des.history.names import describe

    from helpers import assert_identical, cli

    scenario = Path(__file__).resolve().parents[1] / "scenarios" / "woods1-accuracy.toml"
    sets = ("--set", "run.trials=80", "--set", "run.exploit_trials=10", "--set", "learner.population=120",
            "--set", "record.snapshot_every=40", "--runs", "1", "--no-progress")  # fmt: skip
    for name in ("a.h5", "b.h5"):
        done = cli(tmp_path, "run", scenario, "-o", name, *sets)
        assert done.returncode == 0, done.stderr
    assert_identical(tmp_path / "a.h5", tmp_path / "b.h5")
    snaps = an.snapshots(tmp_path / "a.h5", 0)
    assert {f"traits/{k}" for k in ("prediction", "error", "accuracy", "experience", "as_size", "time_stamp")} <= set(
        snaps
    )
    assert snaps["traits/experience"][-1].max() > 0 and describe("runs/0/snapshots/traits/error")[0] == "1"
    rules = an.rules(tmp_path / "a.h5", 0)
    assert np.array_equal(rules["prediction"].to_numpy(), snaps["traits/prediction"][-1])
    assert (an.births(tmp_path / "a.h5", 0)["operator"] == "xcs_ga").any()
