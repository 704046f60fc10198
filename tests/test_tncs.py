"""T-NCS stages on constructed cases: continue/drop with [C] and [D], the
semi-Markov update, and the GA at trial end only."""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from ncs_des.config.loading import load
from ncs_des.kernel.outcomes import Cause, Outcome, StepContext
from ncs_des.plugins.builtin.tncs import TNCSSemiMarkov, TNCSTrialEndGA, continue_or_drop

from helpers import make

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def first_draw_near(u: float) -> np.random.Generator:
    """A generator whose first ``random()`` is within 0.01 of ``u`` (the compiled wheels draw from a
    numpy generator's own stream, so the test picks a seed rather than faking the draw)."""
    seed = next(s for s in range(10_000) if abs(np.random.default_rng(s).random() - u) < 0.01)
    return np.random.default_rng(seed)


def stub_learner(fitness, advocated, u=None, tau=0.1):
    """Just what the continuation stage reads; ``advocated[row]`` is what rule
    ``row`` advocates for the new input (-1: no longer matches)."""
    advocated = np.asarray(advocated)
    return SimpleNamespace(
        pop=SimpleNamespace(fitness=np.asarray(fitness, dtype=np.float64)),
        params=SimpleNamespace(tau=tau),
        rng=first_draw_near(0.5 if u is None else u),
        n_actions=3,
        advocacy=lambda rows, inputs: advocated[rows][None, :],
    )


def running(action, action_set):
    ctx = StepContext(np.zeros(3))
    ctx.action = action
    ctx.action_set = np.asarray(action_set)
    return ctx


X = np.zeros(3)


def test_no_member_matches_drops_with_the_whole_action_set():
    learner = stub_learner([10.0, 20.0, 30.0], [-1, -1, -1])
    ctx = running(1, [0, 1, 2])
    before = learner.rng.bit_generator.state
    assert continue_or_drop(learner, ctx, X) is False
    assert ctx.action_set.tolist() == [0, 1, 2]
    assert learner.pop.fitness.tolist() == [10.0, 20.0, 30.0]  # nobody taxed
    assert learner.rng.bit_generator.state == before  # no roulette: nothing drawn


def test_all_members_match_the_same_action_continue_unchanged():
    learner = stub_learner([10.0, 20.0, 30.0], [1, 1, 1])
    ctx = running(1, [0, 1, 2])
    before = learner.rng.bit_generator.state
    assert continue_or_drop(learner, ctx, X) is True
    assert ctx.action == 1 and ctx.action_set.tolist() == [0, 1, 2]
    assert learner.pop.fitness.tolist() == [10.0, 20.0, 30.0]
    assert learner.rng.bit_generator.state == before  # no roulette: nothing drawn


def test_pick_in_drop_set_drops_and_leaves_only_the_drop_set():
    # [A] = rows 0..3, fitness 10, 20, 30, 40; rows 1 and 3 no longer match -> [D] = {1, 3}
    # cumulative fitness 10, 30, 60, 100: u = 0.2 -> 20 falls in row 1's slice (10, 30]
    learner = stub_learner([10.0, 20.0, 30.0, 40.0], [1, -1, 1, -1], u=0.2)
    ctx = running(1, [0, 1, 2, 3])
    assert continue_or_drop(learner, ctx, X) is False
    assert ctx.action_set.tolist() == [1, 3]  # [C] removed; [D] goes on to [A]-1
    assert learner.pop.fitness.tolist() == [10.0, 20.0, 30.0, 40.0]


def test_pick_in_continue_set_continues_and_taxes_the_drop_set():
    # u = 0.5 -> 50 falls in row 2's slice (30, 60], row 2 is in [C]
    learner = stub_learner([10.0, 20.0, 30.0, 40.0], [1, -1, 1, -1], u=0.5, tau=0.1)
    ctx = running(1, [0, 1, 2, 3])
    assert continue_or_drop(learner, ctx, X) is True
    assert ctx.action == 1 and ctx.action_set.tolist() == [0, 2]
    assert learner.pop.fitness.tolist() == pytest.approx([10.0, 18.0, 30.0, 36.0])  # [D] pays tau


def test_continue_set_switches_to_the_action_it_now_backs_most():
    # all match, but rows 1 and 2 (fitness 20 + 30) now advocate action 2 against row 0's 10 for action 1
    learner = stub_learner([10.0, 20.0, 30.0], [1, 2, 2], tau=0.1)
    ctx = running(1, [0, 1, 2])
    before = learner.rng.bit_generator.state
    assert continue_or_drop(learner, ctx, X) is True
    assert ctx.action == 2 and ctx.action_set.tolist() == [1, 2]
    assert learner.pop.fitness.tolist() == pytest.approx([9.0, 20.0, 30.0])  # row 0 treated as [D]
    assert learner.rng.bit_generator.state == before  # no roulette: nothing drawn


# ------------------------------------------------------------- semi-Markov
def semi_markov_case(reward, done, cause=Cause.ACTION_END, **params):
    learner = SimpleNamespace(
        params=SimpleNamespace(beta=0.5, tau=0.1),
        pop=SimpleNamespace(fitness=np.array([100.0, 200.0, 40.0, 60.0, 80.0])),
        prev_action_set=np.array([3, 4]),  # [A]-1, whose action took 1.5 s
    )
    plugin = make(TNCSSemiMarkov, reward_discount=0.05, internal_discount=0.2, **params)
    plugin.ncs_run_start(learner=learner, world=SimpleNamespace(tick_seconds=0.001), run_index=0)  # 1 tick = 1 ms
    plugin.prev_duration = 1.5
    ctx = StepContext(np.zeros(3), trial_time=8000)  # 8 s into the trial at the decision
    ctx.match = np.array([0, 1, 2])
    ctx.in_action_set = np.array([True, True, False])
    ctx.action_set = np.array([0, 1])
    ctx.outcome = Outcome(reward, done, duration=2000, cause=cause)  # this action lasted 2 s
    return learner, ctx, plugin


def test_semi_markov_update_by_hand():
    learner, ctx, plugin = semi_markov_case(1000.0, True)
    carried = plugin.ncs_reinforce(learner=learner, ctx=ctx)
    f = learner.pop.fitness
    bucket = 0.5 * (100.0 + 200.0)  # beta * S[A]
    r = 1000.0 * math.exp(-0.05 * 10.0)  # t_total = 8 s + 2 s
    assert f[0] == pytest.approx(100.0 * 0.5 + 0.5 * r / 2)
    assert f[1] == pytest.approx(200.0 * 0.5 + 0.5 * r / 2)
    assert f[2] == pytest.approx(40.0 * 0.9)  # [M] - [A] taxed
    paid = math.exp(-0.2 * 1.5) * bucket / 2  # discounted by [A]-1's own duration
    assert f[3] == pytest.approx(60.0 + paid) and f[4] == pytest.approx(80.0 + paid)
    assert len(carried) == 0 and plugin.prev_duration == 0.0  # trial over: nothing to pay next


def test_semi_markov_without_reward_passes_on_the_action_set_and_its_duration():
    learner, ctx, plugin = semi_markov_case(0.0, False)
    carried = plugin.ncs_reinforce(learner=learner, ctx=ctx)
    assert learner.pop.fitness[0] == pytest.approx(50.0)
    assert carried.tolist() == [0, 1]
    assert plugin.prev_duration == pytest.approx(2.0)


@pytest.mark.parametrize("cause, kept", [(Cause.BUMP, 0.75), (Cause.DROPPED, 1.0), (Cause.TIMEOUT, 1.0)])
def test_a_bump_tax_costs_only_the_action_set_a_bump_stopped(cause, kept):
    """bump_tax 0.25: [A] keeps (1 - beta) f, then three quarters of it; [A]-1 is paid
    from the bucket as before, [M]-[A] taxed by tau; no other cause is taxed."""
    learner, ctx, plugin = semi_markov_case(0.0, False, cause, bump_tax=0.25)
    carried = plugin.ncs_reinforce(learner=learner, ctx=ctx)
    f = learner.pop.fitness
    paid = math.exp(-0.2 * 1.5) * 0.5 * 300.0 / 2
    np.testing.assert_allclose(f, [50.0 * kept, 100.0 * kept, 36.0, 60.0 + paid, 80.0 + paid])
    assert carried.tolist() == [0, 1]  # the chain goes on (bump_ends_chain is apart)


@pytest.mark.parametrize("cause, ends", [(Cause.BUMP, True), (Cause.DROPPED, False), (Cause.TIMEOUT, False)])
def test_bump_ends_chain_leaves_the_bumped_action_set_unpaid(cause, ends):
    """bump_ends_chain: [A] still pays its bucket to [A]-1, but a bump returns no
    [A]-1 for the next action set to pay (and no duration to discount it by);
    any other cause passes [A] on as usual."""
    learner, ctx, plugin = semi_markov_case(0.0, False, cause, bump_ends_chain=True)
    carried = plugin.ncs_reinforce(learner=learner, ctx=ctx)
    paid = math.exp(-0.2 * 1.5) * 0.5 * 300.0 / 2
    np.testing.assert_allclose(learner.pop.fitness, [50.0, 100.0, 36.0, 60.0 + paid, 80.0 + paid])
    assert carried.tolist() == ([] if ends else [0, 1])
    assert plugin.prev_duration == pytest.approx(0.0 if ends else 2.0)


def test_trial_end_ga_fires_only_at_trial_end(build):
    world, _, learner = build(learner={"population": 20})
    ctx = StepContext(np.zeros(16))
    before = learner.pop.ids.copy()
    ga = make(TNCSTrialEndGA, per_trial=2)
    assert ga.ncs_discover(learner=learner, ctx=ctx) == 0
    assert np.array_equal(learner.pop.ids, before)
    ctx.trial_end = True
    assert ga.ncs_discover(learner=learner, ctx=ctx) == 2
    assert (learner.pop.ids != before).sum() >= 1  # offspring written (four, maybe onto each other)
    assert learner.pop.ids.max() - before.max() == 4  # four new rule ids: two GA events, two offspring each


def test_centred_covering_puts_a_gaussian_on_the_input(build):
    world, _, learner = build(
        learner={"population": 30, "plugins": {"representation": "rbf", "cover": "centred_random"}},
        params={"rbf": {"bias": False}, "extra_node": {"threshold": 0.1}},
    )
    from ncs_des.plugins.builtin.covering import centred_rules

    x = world.sensor(world.blank_cells[3])
    batch = centred_rules(learner, x, 50)
    c = batch.genes["centres"]  # views into the batch's genome: the write landed there
    on_input = (c == x).all(axis=-1)  # (rules, nodes)
    assert (on_input.sum(axis=1) >= 1).all()
    node = on_input.argmax(axis=1)
    assert (node < batch.hidden).all()  # a connected node
    # the Gaussian answers 1 on the input, so most candidates match it
    acts = learner.advocacy_of(batch.genes, batch.hidden, x[None, :])[0]
    assert (acts >= 0).mean() > 0.6


# ------------------------------------------------------------ section 8.1 on real cases
def paper_continuation(A, advocated, f, tau, draw):
    """Section 8.1 by hand, rule by rule: ``(continue?, running action, new [A],
    fitness after)``.  ``advocated[i]``: what rule ``A[i]`` advocates for the new
    input (-1: it no longer matches); ``draw()``: the roulette's uniform number."""
    f = f.copy()
    C = [r for r, a in zip(A, advocated, strict=True) if a >= 0]
    D = [r for r, a in zip(A, advocated, strict=True) if a < 0]
    action_of = dict(zip(A, advocated, strict=True))
    if not C:  # none matches: [A] moves to [A]-1 whole
        return False, None, list(A), f
    if D:  # roulette over the whole of [A] by fitness
        point, walked, pick = draw() * sum(f[r] for r in A), 0.0, A[-1]
        for r in A:
            walked += f[r]
            if point < walked:
                pick = r
                break
        if pick in D:  # [C] leaves [A]; [D] moves to [A]-1
            return False, None, D, f
        for r in D:  # continue: [D] leaves [A], taxed
            f[r] = f[r] * (1 - tau)
    totals = {}
    for r in C:
        totals[action_of[r]] = totals.get(action_of[r], 0.0) + f[r]
    best = max(sorted(totals), key=lambda a: totals[a])  # the lowest action of equal totals, as argmax
    for r in C:
        if action_of[r] != best:  # treated like [D]
            f[r] = f[r] * (1 - tau)
    return True, best, [r for r in C if action_of[r] == best], f


def test_the_continuation_stage_is_section_8_1_on_real_cases_of_phototaxis(monkeypatch):
    """Every continuation decision of 8 phototaxis trials (some 2600), captured as it was made
    (the input, [A], what each member now advocates, the fitness, the random
    state) and replayed through :func:`paper_continuation`: the same decision,
    running action, [A] and fitness, bit for bit; every branch of 8.1 is met."""
    from ncs_des.config.loading import load
    from ncs_des.learner.learner import Learner
    from ncs_des.runs.build import execute

    # captured where the kernel asks the learner: the built-in stages take the fused continuation there
    original, cases = Learner.continue_action, []

    def captured(learner, ctx, x):
        A = np.array(ctx.action_set)
        case = {"A": A, "f": learner.pop.fitness.copy(), "tau": learner.params.tau,
                "advocated": learner.advocacy(A, x[None, :])[0] if len(A) else A,
                "state": learner.rng.bit_generator.state, "action": ctx.action}  # fmt: skip
        result = original(learner, ctx, x)
        case.update(
            result=result, after_action=ctx.action, after_A=np.array(ctx.action_set), after_f=learner.pop.fitness.copy()
        )
        cases.append(case)
        return result

    monkeypatch.setattr(Learner, "continue_action", captured)
    scenario = SCENARIOS / "phototaxis.toml"  # the box task's [A] rarely changes action
    execute(load(scenario, ["run.trials=8", "run.runs=1", "record.trajectory_every=0"]), 0)
    branches = {"none match": 0, "pick in [D]": 0, "pick in [C]": 0, "all match": 0, "action changed": 0}
    for case in cases:
        rng = np.random.Generator(np.random.PCG64())
        rng.bit_generator.state = case["state"]
        go, action, A, f = paper_continuation(
            list(case["A"]), list(case["advocated"]), case["f"], case["tau"], rng.random
        )
        assert case["result"] == go
        assert sorted(case["after_A"].tolist()) == sorted(int(r) for r in A)
        np.testing.assert_array_equal(case["after_f"], f)
        if go:
            assert case["after_action"] == action
        matching = (np.asarray(case["advocated"]) >= 0).sum()
        if matching == 0:
            branches["none match"] += 1
        elif matching < len(case["A"]):
            branches["pick in [C]" if go else "pick in [D]"] += 1
        else:
            branches["all match"] += 1
        branches["action changed"] += go and action != case["action"]
    assert len(cases) > 1000 and all(branches.values()), branches


ROBOT_SCENARIOS = ("phototaxis", "phototaxis-obstacle", "phototaxis-random-construct", "phototaxis-swap")
# what the paper varies between its robot experiments (sections 8.3, 9.1-9.4): the
# arena, the inputs, the hidden layer, the constructivism seeding, the length and the change
PAPER_VARIES = {"title", "world.box", "world.ir", "learner.hidden", "learner.psi_init", "learner.omega_init",
                "run.trials", "changes"}


def flat(tree, prefix=""):
    """``{"a.b": value}`` for a nested mapping (lists are values)."""
    out = {}
    for key, value in tree.items():
        if isinstance(value, dict) and key != "plugins":
            out.update(flat(value, f"{prefix}{key}."))
        else:
            out[prefix + key] = value
    return out


def test_robot_scenarios_share_one_set_of_tncs_defaults():
    configs = {n: flat(load(SCENARIOS / f"{n}.toml").config.model_dump(mode="json")) for n in ROBOT_SCENARIOS}
    base = configs["phototaxis"]
    for name, cfg in configs.items():
        differ = {k for k in base.keys() | cfg.keys() if base.get(k) != cfg.get(k)}
        assert differ <= PAPER_VARIES, (name, sorted(differ - PAPER_VARIES))


@pytest.mark.parametrize("name", ROBOT_SCENARIOS)
def test_robot_mutation_rate_stays_in_its_seeding_range(name):
    """Section 8.3: mu "(conservatively) in the range [0.0-0.01]", wider settings "not used throughout"."""
    cfg = load(SCENARIOS / f"{name}.toml").config
    assert list(cfg.learner.mu_init) == [0.0, 0.01]
    assert cfg.params["self_adaptive"].rate_max == cfg.learner.mu_init[1]


@pytest.mark.parametrize("rate_max", [1.0, 0.01])
def test_trial_end_ga_alone_raises_the_mean_mu_not_its_median(build, rate_max):
    """docs/results.md's reading of the rising mean mu: with no fitness signal on mu,
    the GA's own operators (fitness roulette, mu' = mu exp(N(0,1)), deletion on 1/f)
    raise the mean of mu by up to exp((e^0.5 - 1) k / N) after k births, and leave its
    median where it was. Capped at the seeding range's top, the mean cannot rise 2x."""
    n, invocations = 200, 200  # 400 births: two generations' worth
    means, medians = [], []
    for seed in range(10):
        _, _, learner = build(learner={"population": n, "mu_init": [0.0, 0.01]},
                              run={"seed": seed}, params={"self_adaptive": {"rate_max": rate_max}})
        seeded_mean, seeded_median = learner.pop.mu.mean(), np.median(learner.pop.mu)
        ga = TNCSTrialEndGA(TNCSTrialEndGA.Params(per_trial=invocations))
        ga.ncs_discover(learner, SimpleNamespace(trial_end=True))
        means.append(learner.pop.mu.mean() / seeded_mean)
        medians.append(np.median(learner.pop.mu) / seeded_median)
    neutral = math.exp((math.e ** 0.5 - 1) * 2 * invocations / n)  # 3.66: uniform parents and deletions
    if rate_max == 1.0:
        assert 1.8 < np.mean(means) < neutral
    else:
        assert np.mean(means) < 1.3
    assert 0.7 < np.mean(medians) < 1.3
