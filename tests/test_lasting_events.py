"""Lasting actions as events: the kernel waits on the first of its timers (the
sensor sample, the action's time-out, the trial's limit) and the world's own
bump and goal events, which the world triggers itself."""

from __future__ import annotations

from typing import Literal

import numpy as np
import pytest
import simpy

from ncs_des.errors import ContractBroken
from ncs_des.kernel.outcomes import Cause, Outcome
from ncs_des.kernel.simulation import Plan, simulate
from ncs_des.kernel.trial import TrialStats, perform_action, perform_lasting, perform_move, performer
from ncs_des.kernel.world import TimedWorld, World, WorldConfig
from ncs_des.worlds import check_world

from helpers import InertAgent


class Ctx:
    """The two fields of a decision that performing an action reads."""

    def __init__(self, action=0):
        self.action = action
        self.controls = None
        self.match = self.action_set = ()


class Steady(InertAgent):
    """An agent for whole trials: every decision the same action, kept at every sample, nothing learnt."""

    def decide(self, x, explore, trial, time):
        return Ctx()


class Keeps:
    """A learner stand-in that keeps every action running, and counts the samples it was asked at."""

    def __init__(self):
        self.asked = []

    def continue_action(self, ctx, x):
        self.asked.append(float(x[0]))
        return True


class ProbeConfig(WorldConfig):
    kind: Literal["probe"] = "probe"


class Probe(TimedWorld):
    """A world whose bump comes from outside, at ``bump_at`` ticks after the
    action starts (a process triggers it, as a link's message would), with a
    reflex of ``reflex_ticks``; ``bump_at`` None: no contact."""

    kind = "probe"
    Config = ProbeConfig
    n_inputs = 1
    n_actions = 2

    def __init__(self, bump_at=None, reflex_ticks=30, sample=100, max_action=500, max_trial=10_000, step=1,
                 goal=False):
        self.bump_at, self.reflex_ticks, self.goal = bump_at, reflex_ticks, goal
        self.sample_ticks, self.max_action_ticks, self.max_trial_ticks = sample, max_action, max_trial
        self.step_ticks = step
        self.asked: list[int] = []
        self.pending: simpy.Event | None = None

    def reset(self):
        return np.zeros(1)

    def observe(self):
        return np.full(1, float(len(self.asked)))

    def act(self, env, action, ticks, controls=None):
        self.asked.append(ticks)
        self.stretch_began = env.now
        if self.bump_at is None:
            return None
        if self.pending is None:  # one pending event per action, triggered from outside
            self.pending = env.event()
            env.process(self._contact(env))
        return self.pending

    def _contact(self, env):
        yield env.timeout(self.bump_at)
        cause = Cause.GOAL if self.goal else Cause.BUMP
        since = int(env.now - self.stretch_began)
        self.pending.succeed(Outcome(5.0 if self.goal else 0.0, self.goal, since, cause))

    def reflex(self, env, outcome):
        self.pending = None  # the action is over: the next one gets its own event
        return env.timeout(self.reflex_ticks, value=0 if outcome.cause is Cause.GOAL else self.reflex_ticks)


def run_one(world, agent=None, in_trial=0):
    env = simpy.Environment()
    stats = TrialStats(0, True, 0, None)
    stats.elapsed = in_trial
    out = perform_action(env, world, Ctx(), stats, agent)
    return out, env, stats


def test_a_bump_from_outside_ends_the_action_after_its_reflex():
    # samples at 100 and 200; the bump at 250 (50 ticks into the third stretch); then 30 ticks of reversal
    world = Probe(bump_at=250)
    agent = Keeps()
    out, env, stats = run_one(world, agent)
    assert out == Outcome(0.0, False, 280, Cause.BUMP)
    assert env.now == 280
    assert world.asked == [100, 100, 100]  # the same pending event handed to each stretch
    assert agent.asked == [1.0, 2.0] and stats.causes[Cause.SENSOR_SAMPLE] == 2


def test_the_goal_ends_the_action_and_its_turnaround_is_in_no_action():
    world = Probe(bump_at=130, reflex_ticks=70, goal=True)
    out, env, _ = run_one(world, Keeps())
    assert out == Outcome(5.0, True, 130, Cause.GOAL)
    assert env.now == 200  # the turnaround ran on the clock


def test_a_world_event_at_the_timers_tick_wins():
    world = Probe(bump_at=200)
    out, env, stats = run_one(world, Keeps())
    assert out.cause is Cause.BUMP and out.duration == 230
    assert stats.causes[Cause.SENSOR_SAMPLE] == 1  # at 100 only: at 200 the bump, not a sample


@pytest.mark.parametrize(("max_action", "max_trial", "in_trial", "expected"), [
    (500, 10_000, 0, Outcome(0.0, False, 500, Cause.TIMEOUT)),     # the action's time-out
    (500, 1_000, 700, Outcome(0.0, False, 300, Cause.STEP_LIMIT)),  # the trial's limit first
    (500, 1_200, 700, Outcome(0.0, False, 500, Cause.STEP_LIMIT)),  # both at once: the trial's limit
    (450, 10_000, 0, Outcome(0.0, False, 450, Cause.TIMEOUT)),     # a time-out between two samples
])
def test_the_kernels_timers(max_action, max_trial, in_trial, expected):
    world = Probe(max_action=max_action, max_trial=max_trial)
    out, env, _ = run_one(world, Keeps(), in_trial)
    assert out == expected
    assert env.now == expected.duration


def test_the_timers_fall_on_whole_world_steps():
    # step 30: a sample period of 100 is a 90-tick timer; the time-out at 200 ends after 7 steps (210)
    world = Probe(sample=100, max_action=200, step=30)
    out, env, _ = run_one(world, Keeps())
    assert world.asked == [90, 90, 30]
    assert out == Outcome(0.0, False, 210, Cause.TIMEOUT)


def test_a_drop_at_a_sample_ends_the_action():
    class Drops(Keeps):
        def continue_action(self, ctx, x):
            super().continue_action(ctx, x)
            return len(self.asked) < 3

    out, env, stats = run_one(Probe(), Drops())
    assert out == Outcome(0.0, False, 300, Cause.DROPPED) and stats.causes[Cause.SENSOR_SAMPLE] == 3


def test_which_driver():
    """One way to drive each kind of world: a timed world's actions by its events, a world's by its one event."""
    assert performer(Probe()) is perform_lasting
    assert performer(World()) is perform_move
    assert not hasattr(TimedWorld, "advance")  # the older one-event-per-stretch interface is gone


def test_a_trial_limit_off_the_world_step_ends_at_the_first_whole_step_past_it():
    """The timers fall on whole world steps, at least one: a trial limit that is not a whole number of
    steps (250 ticks, steps of 30) is met at the step that passes it, 270, as a truncation."""
    world = Probe(sample=100, max_action=10_000, max_trial=250, step=30)
    agent = Keeps()
    out, env, stats = run_one(world, agent)
    assert world.asked == [90, 90, 60, 30]
    assert out == Outcome(0.0, False, 270, Cause.STEP_LIMIT) and env.now == 270
    assert len(agent.asked) == 3 and stats.causes[Cause.SENSOR_SAMPLE] == 3


class Wrong(Probe):
    def __init__(self, answer, **kw):
        super().__init__(**kw)
        self.answer = answer

    def act(self, env, action, ticks, controls=None):
        return self.answer(env)


def checked(world):
    """Run one trial of ``world`` through the kernel's checked loop; the error it stops with."""

    with pytest.raises(ContractBroken) as err:
        simulate(world, Steady(), Plan(trials=1, max_steps_per_trial=3))
    return str(err.value)


@pytest.mark.parametrize(("answer", "says"), [
    (lambda env: 7, "act() returned int, expected a SimPy event"),
    (lambda env: env.timeout(10, value="bump"), "act() answered a bad event: expected an Outcome"),
    (lambda env: env.timeout(10, value=Outcome(0.0, False, 50, Cause.BUMP)), "0 .. 10, got 50"),
    (lambda env: env.timeout(10, value=Outcome(0.0, False, 10, Cause.SENSOR_SAMPLE)), "expected Outcome.cause one of"),
    (lambda env: env.timeout(10, value=Outcome(1.0, False, 10, Cause.GOAL)), "terminated True exactly"),
])
def test_a_bad_world_event_is_blamed_on_the_world(answer, says):
    message = checked(Wrong(answer))
    assert says in message and "world 'probe' (test_lasting_events.Wrong)" in message


def test_a_bad_reflex_is_blamed_on_the_world():
    class BadReflex(Probe):
        def reflex(self, env, outcome):
            return env.timeout(5, value=9)

    message = checked(BadReflex(bump_at=50))
    assert "reflex() answered a bad event" in message and "0 .. 5, got 9" in message


def test_check_world_drives_a_world_by_its_events():
    check_world(Probe(bump_at=250), steps=20)
    with pytest.raises(AssertionError, match=r"act\(\) answered a bad event"):
        check_world(Wrong(lambda env: env.timeout(10, value=Outcome(0.0, False, 99, Cause.BUMP))), steps=5)


def test_a_run_ends_when_its_last_trial_does_not_at_an_abandoned_timer():
    # the goal 120 ticks into the first stretch, a 10-tick turnaround: the stretch's timer (at 200) is abandoned
    env = simulate(Probe(bump_at=120, reflex_ticks=10, goal=True), Steady(), Plan(trials=1))
    assert env.now == 130


def test_a_bad_event_kept_over_several_stretches_is_blamed_once_on_the_world():
    """A world that hands the same pending event to every stretch of an action (as Probe does) and
    answers it badly: the breach reaches the trial loop, named and placed, not SimPy's own loop."""
    class LateAndBad(Probe):
        def _contact(self, env):
            yield env.timeout(self.bump_at)
            self.pending.succeed("bump")

    message = checked(LateAndBad(bump_at=250, sample=100))  # three stretches before the event
    assert "act() answered a bad event: expected an Outcome" in message
    assert message.startswith("world 'probe' (test_lasting_events.")
    assert "LateAndBad) at trial 0 after 0 steps: " in message
