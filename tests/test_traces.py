"""Eligibility traces for T-NCS (``tncs_traces``): a hand-computed trial, and lambda 0 is T-NCS bit for bit."""

from __future__ import annotations

from math import exp
from pathlib import Path

import numpy as np
import pytest

from ncs_des.kernel.outcomes import Outcome, StepContext
from ncs_des.plugins.builtin.traces import TNCSTraces, TraceParams

from helpers import assert_identical, cli

REPO = Path(__file__).resolve().parents[1]


def step(learner, plugin, rows, ticks, trial_time, reward=0.0, done=False):
    ctx = StepContext(np.zeros(3), True, learner.step_count, 0, trial_time)
    ctx.match = ctx.action_set = np.array(rows)
    ctx.match_actions = np.zeros(len(rows), dtype=np.int64)
    ctx.in_action_set = np.ones(len(rows), dtype=bool)
    ctx.outcome = Outcome(reward, done, ticks)
    learner.prev_action_set = plugin.ncs_reinforce(learner, ctx)


def test_a_trial_of_four_action_sets_by_hand(build):
    """beta 0.5, no tax, lambda 0.5, eta 0.05 /s, phi 0.01 /s, one tick a second; every rule starts at 10.
    A1 = {0, 1} (2 s), A2 = {2} (1 s), A3 = {3, 4} (1 s), A4 = {5} (1 s) reaches the goal, reward 100 after
    5 s: R = 100 exp(-0.05).  A bucket is split over the earlier sets k = 1.. in proportion to lambda^(k-1),
    the reward over k = 0.. in proportion to lambda^k, each share discounted exp(-eta x the time since)."""
    _, _, learner = build(learner={"beta": 0.5, "tau": 0.0})
    learner.pop.fitness[:] = 10.0
    plugin = TNCSTraces(TraceParams(**{"lambda": 0.5, "reward_discount": 0.01, "internal_discount": 0.05}))
    plugin.tick_seconds = 1.0
    f = learner.pop.fitness
    step(learner, plugin, [0, 1], 2, 0)  # pays its bucket 10 to nobody: 5 each
    step(learner, plugin, [2], 1, 2)  # one earlier set: T-NCS, bucket 5 to A1 as exp(-0.05 x 2) 5 / 2 each
    a1 = 5 + exp(-0.1) * 5 / 2
    assert f[[0, 1]].tolist() == pytest.approx([a1, a1]) and f[2] == 5.0
    step(learner, plugin, [3, 4], 1, 3)  # bucket 10 split 2/3 : 1/3 over A2 (1 s back) and A1 (3 s back)
    a2 = 5 + 2 / 3 * exp(-0.05) * 10
    a1 += 1 / 3 * exp(-0.15) * 10 / 2
    assert f[2] == pytest.approx(a2) and f[0] == pytest.approx(a1) and f[3] == 5.0
    step(learner, plugin, [5], 1, 4, reward=100.0, done=True)
    r = 100 * exp(-0.01 * 5)
    # the bucket 5 over A3, A2, A1 as 1 : 0.5 : 0.25 (/1.75), 1, 2 and 4 s back; the reward beta r = 0.5 r over
    # A4, A3, A2, A1 as 1 : 0.5 : 0.25 : 0.125 (/1.875), 0, 1, 2 and 4 s back
    a3 = 5 + exp(-0.05) * 5 / 1.75 / 2 + 0.5 / 1.875 * exp(-0.05) * 0.5 * r / 2
    a2 += 0.5 / 1.75 * exp(-0.1) * 5 + 0.25 / 1.875 * exp(-0.1) * 0.5 * r
    a1 += 0.25 / 1.75 * exp(-0.2) * 5 / 2 + 0.125 / 1.875 * exp(-0.2) * 0.5 * r / 2
    assert f[5] == pytest.approx(5 + 0.5 * r / 1.875)
    assert f[[3, 4]].tolist() == pytest.approx([a3, a3]) and f[2] == pytest.approx(a2)
    assert f[[0, 1]].tolist() == pytest.approx([a1, a1]) and f[6:].tolist() == [10.0] * 4
    assert len(learner.prev_action_set) == 0 and plugin.history == []


def test_an_overwritten_rule_leaves_the_earlier_sets(build):
    """Rule 1 of A1 is overwritten (a new id in its row) before A1 is paid from two steps on: rule 0 alone
    takes A1's share, a third of the bucket 5 (lambda 0.5: 1 : 0.5 over A2, A1; no discount)."""
    _, _, learner = build(learner={"beta": 0.5, "tau": 0.0})
    learner.pop.fitness[:] = 10.0
    plugin = TNCSTraces(TraceParams(**{"lambda": 0.5, "internal_discount": 0.0}))
    plugin.tick_seconds = 1.0
    step(learner, plugin, [0, 1], 1, 0)
    step(learner, plugin, [2], 1, 1)
    learner.pop.ids[1] = learner.pop.next_id  # as covering would write it
    before = learner.pop.fitness[[0, 1]].copy()
    step(learner, plugin, [3], 1, 2)
    assert learner.pop.fitness[0] == pytest.approx(before[0] + 5 / 3) and learner.pop.fitness[1] == before[1]


def test_lambda_zero_is_the_semi_markov_bucket_brigade_bit_for_bit(tmp_path):
    sets = ("--set", "run.trials=4", "--set", "run.runs=1", "--set", "learner.population=60", "--no-progress")
    assert cli(tmp_path, "run", REPO / "scenarios" / "phototaxis.toml", "-o", "sm.h5", *sets).returncode == 0
    traced = cli(
        tmp_path,
        "run",
        REPO / "scenarios" / "phototaxis-traces.toml",
        "-o",
        "tr.h5",
        *sets,
        "--set",
        "params.tncs_traces.lambda=0",
    )
    assert traced.returncode == 0, traced.stderr
    assert_identical(tmp_path / "sm.h5", tmp_path / "tr.h5")
    on = cli(tmp_path, "run", REPO / "scenarios" / "phototaxis-traces.toml", "-o", "on.h5", *sets)
    assert on.returncode == 0
    with pytest.raises(AssertionError):  # lambda 0.5 pays more: the histories part
        assert_identical(tmp_path / "sm.h5", tmp_path / "on.h5")


@pytest.mark.parametrize("base", ["phototaxis", "phototaxis-obstacle"])
def test_the_traces_scenarios_differ_from_theirs_only_in_the_reinforcement(base):
    """Same seeds, arena, rules and T-NCS values: the comparison measures the traces alone."""
    from ncs_des.config.loading import load

    plain = load(REPO / "scenarios" / f"{base}.toml").config.model_dump(mode="json")
    traced = load(REPO / "scenarios" / f"{base}-traces.toml").config.model_dump(mode="json")
    semi, trace = plain["params"].pop("tncs_semi_markov"), traced["params"].pop("tncs_traces")
    assert {k: v for k, v in trace.items() if k in semi} == semi and trace["lambda_"] == 0.5
    assert plain["learner"]["plugins"].pop("reinforce") == "tncs_semi_markov"
    assert traced["learner"]["plugins"].pop("reinforce") == "tncs_traces"
    plain.pop("title"), traced.pop("title")
    assert plain == traced
