"""World kind ``robot`` against a fake robot on loopback (tests/robot_fake.py), in this process.

The fake robot speaks the protocol with canned behaviour: its hello, a
sensors message at each trial start and every sample period of its clock
(``speed`` times wall time), and per trial a script of bumps and goals, each
followed by its ``ready``.  Every wait is bounded (a socket read with a timeout;
the world's own timeouts are short here).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
from robot_fake import FakeRobot

from ncs_des.config.loading import load
from ncs_des.errors import LinkLost, NcsError, ScenarioError
from ncs_des.kernel.outcomes import Cause, StepContext
from ncs_des.kernel.simulation import Observers, Plan, simulate
from ncs_des.kernel.trial import TrialStats, perform_action
from ncs_des.link.protocol import Motor, Stop, TrialStart
from ncs_des.runs.validation import check
from ncs_des.worlds.arena import SwapInputs
from ncs_des.worlds.robot import RobotConfig, RobotWorld

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "phototaxis-robot.toml"


def world_at(address: str, **keys) -> RobotWorld:
    return RobotWorld(RobotConfig(kind="robot", address=address, silence_timeout_s=1.0, connect_timeout_s=1.0, **keys))


class Steady:
    """An agent that drives ``action`` and keeps it at every sample; ``think`` wall seconds
    of work per decision (a slow learner)."""

    covers = ga_events = 0

    def __init__(self, action: int = 0, think: float = 0.0):
        self.action, self.think = action, think
        self.outcomes: list = []

    def decide(self, x, explore, trial, trial_time):
        end = time.perf_counter() + self.think
        while time.perf_counter() < end:  # the work of a slow learner, on the CPU
            pass
        ctx = StepContext(x, explore, 0, trial, trial_time)
        ctx.action, ctx.match, ctx.action_set = self.action, [], []
        return ctx

    def continue_action(self, ctx, x) -> bool:
        return True

    def learn(self, ctx, outcome) -> None:
        self.outcomes.append(outcome)

    def end_trial(self, ctx) -> None:
        pass

    def trial_fields(self) -> dict:
        return {}


def run_trials(world, agent, trials: int) -> list:
    records: list = []
    env = world.clock(0)
    simulate(world, agent, Plan(trials=trials), observers=Observers(trial_end=lambda learner, record: records.append(
        dict(record))), env=env)  # fmt: skip
    world.close()
    return records


# ----------------------------------------------------------------- config
def test_the_address_is_validated_and_overridable():
    loaded = load(SCENARIO, ["world.address=tcp://[::1]:6000"])
    assert loaded.config.world.address == "tcp://[::1]:6000"
    assert load(SCENARIO).config.world.address == "tcp://127.0.0.1:5555"
    for bad, said in [("udp://x:1", "expected tcp://HOST:PORT"), ("tcp://x:0", "a port in 1..65535"),
                      ("tcp://x", "expected tcp://HOST:PORT")]:  # fmt: skip
        with pytest.raises(ScenarioError, match="world.address") as err:
            load(SCENARIO, [f"world.address={bad}"])
        assert said in str(err.value) and "\n" not in str(err.value)


def test_validate_needs_no_robot():
    """Nothing listens at the scenario's address: the check builds the world, round-trips its
    state and computes the run's root attributes, and connects to nothing."""
    loaded = load(SCENARIO, ["world.address=tcp://127.0.0.1:9"])
    checked = check(loaded, root=True)
    assert checked.root is not None and checked.root["world_kind"] == "robot"
    # the arena's scripted optimum, in the event arena (the stepped one's: 11.98 s, docs/parameters.md)
    assert checked.root["optimal_time"] == pytest.approx(11.967214)
    world = RobotWorld(loaded.config.world)
    assert world.link is None and (world.n_inputs, world.n_actions, world.sample_ticks) == (3, 3, 100)
    assert world.max_trial_ticks == 300_000


def test_the_state_is_the_trial_counter_and_the_input_order():
    world = world_at("tcp://127.0.0.1:9")
    world.apply_change(SwapInputs(kind="swap_inputs", at_trial=0, inputs=(0, 2)))
    world.trial = 7
    twin = world_at("tcp://127.0.0.1:9")
    twin.load_state(world.save_state())
    assert twin.save_state() == {"trial": 7, "order": [2, 1, 0]}
    for bad in ({"trial": -1, "order": [0, 1, 2]}, {"trial": 1, "order": [0, 0, 1]}, {"trial": True, "order": []}):
        with pytest.raises(ValueError):
            twin.load_state(bad)


# ------------------------------------------------------------------ hello
def test_a_hello_that_does_not_fit_names_every_field_on_one_line():
    with FakeRobot(hello={"inputs": ("light0", "light1"), "controls": ("sharpness",)}, sample_period_ms=50) as robot:
        world = world_at(robot.address)
        with pytest.raises(ScenarioError) as err:
            world.clock(0)
    line = str(err.value)
    assert "\n" not in line and line.startswith(f"{robot.address}: the robot 'fake' does not fit")
    assert 'inputs: the robot\'s is ["light0", "light1"], the scenario\'s ["light0", "light1", "light2"]' in line
    assert 'controls: the robot\'s is ["sharpness"], the scenario\'s []' in line
    assert "sample_period_ms: the robot's is 50, the scenario's 100" in line
    assert "actions" not in line and world.link is None


def test_the_ir_scenario_wants_six_inputs():
    want = r'inputs: .* the scenario\'s \["light0", "light1", "light2", "ir0"'
    with FakeRobot() as robot, pytest.raises(ScenarioError, match=want):
        world_at(robot.address, ir=True).clock(0)


# ---------------------------------------------------------- bump and goal
def test_a_bump_then_ready_is_a_bump_whose_duration_holds_the_reflex():
    """The robot bumps 250 ms (robot time) after the motor command and is ready 300 ms later:
    the action lasts the contact's time plus the reversal, on the robot's clock."""
    with FakeRobot(script=[(250, "bump", 300)], speed=5) as robot:
        world = world_at(robot.address)
        env = world.clock(0)
        x = world.reset()
        assert x.tolist() == [1.0, 2.0, 3.0] and x is not world.observe()
        ctx = StepContext(x)
        ctx.action = 2
        stats = TrialStats(0, True, env.now, None)
        out = perform_action(env, world, ctx, stats)
        world.close()
        deadline = time.monotonic() + 5  # close() sent the Stop: the fake robot's thread reads it before it stops
        while len(robot.received) < 4 and time.monotonic() < deadline:
            time.sleep(0.01)
    assert out.cause is Cause.BUMP and out.reward == 0.0 and not out.terminated
    assert 550 <= out.duration <= 650, out  # 250 + 300, plus the motor message's way (5 robot ms a wall ms)
    assert env.now >= out.duration
    assert stats.causes[Cause.SENSOR_SAMPLE] == 2  # samples at 100 and 200 ms
    assert [type(m) for m in robot.received[1:]] == [TrialStart, Motor, Stop]
    assert robot.received[2] == Motor("right", 2, None)


def test_the_goal_ends_the_trial_and_the_records_carry_the_link_counts():
    script = [(200, "bump", 100), (300, "goal", 400)]
    with FakeRobot(script=script, speed=5) as robot:
        records = run_trials(world_at(robot.address), Steady(), 2)
    assert [r["reached"] for r in records] == [1, 1]
    assert [r["bumps"] for r in records] == [1, 1] and [r["actions"] for r in records] == [2, 2]
    for r in records:
        # 200 + 100 + 300 ms of robot time, plus the motors' way; a learner late on the robot's clock (a loaded
        # machine) sees the messages on its own, earlier, clock: a few ms less
        assert 0.55 <= r["time_to_goal"] <= 0.8, r
        assert r["overruns"] == 0 and r["stale_samples"] == 0
    assert [m.trial for m in robot.received if isinstance(m, TrialStart)] == [0, 1]


def test_lost_readings_are_stale_samples():
    """Every other periodic reading lost (the answer to trial_start is kept): the samples whose
    reading does not come are stale."""
    with FakeRobot(script=[(1000, "goal", 100)], speed=5, drop=lambda n: n % 2 == 0) as robot:
        records = run_trials(world_at(robot.address), Steady(), 1)
    (r,) = records
    assert r["reached"] == 1 and r["samples"] >= 9
    assert 4 <= r["stale_samples"] <= 7, r  # the readings at 100, 300, ..., 900 ms lost (and none late, mostly)


def test_a_slow_learner_overruns_and_strict_realtime_stops_it():
    """40 ms of wall time per decision at speed 10 is 400 ms of robot time, four sample periods."""
    script = [(150, "bump", 50)] * 3 + [(150, "goal", 50)]
    with FakeRobot(script=script, speed=10) as robot:
        records = run_trials(world_at(robot.address), Steady(think=0.04), 1)
    assert records[0]["reached"] == 1 and records[0]["overruns"] >= 3, records
    with FakeRobot(script=script, speed=10) as robot:
        world = world_at(robot.address, strict_realtime=True)
        with pytest.raises(NcsError, match="strict_realtime: the learner fell") as err:
            run_trials(world, Steady(think=0.04), 1)
        world.close()
    assert "\n" not in str(err.value) and str(err.value).startswith(robot.address)


# ------------------------------------------------------------- link faults
def test_a_refused_connection_is_one_line():
    with FakeRobot() as robot:
        address = robot.address
    start = time.monotonic()
    with pytest.raises(LinkLost) as err:
        world_at(address).clock(0)
    assert time.monotonic() - start < 2 and "\n" not in str(err.value)
    assert str(err.value).startswith(f"{address}: could not connect to the robot")


def test_a_robot_that_never_says_hello_times_out():
    with FakeRobot(silent_hello=True) as robot:
        start = time.monotonic()
        with pytest.raises(LinkLost, match="sent no hello within connect_timeout_s = 0.3 s"):
            RobotWorld(RobotConfig(kind="robot", address=robot.address, connect_timeout_s=0.3)).clock(0)
        assert 0.3 <= time.monotonic() - start < 2


@pytest.mark.parametrize(("fault", "said"), [
    ({"close_after": 8}, "the robot closed the connection after 8 messages"),
    ({"go_silent_after": 8}, "the robot fell silent (no message for silence_timeout_s = 1 s)"),
])  # fmt: skip
def test_a_robot_lost_mid_trial_is_one_line(fault, said):
    with FakeRobot(script=[(5000, "goal", 100)], speed=10, **fault) as robot:
        world = world_at(robot.address)
        start = time.monotonic()
        with pytest.raises(LinkLost) as err:
            run_trials(world, Steady(), 1)
        assert time.monotonic() - start < 3
    line = str(err.value)
    assert "\n" not in line and said in line and "in trial 0" in line and "--resume" in line, line


@pytest.mark.parametrize(("bad", "said"), [
    (b'{"type":"sensors","t":5.0,"values":[1,2]}\n', "message 4 (sensors) is out of the protocol's spec: field "
                                                     "'values': expected the hello's 3 readings, got 2"),
    (b'{"type":"sensors","t":5.0,"values":[1,NaN,3]}\n', "message 4: not JSON"),
    (b'{"type":"bump","seq":7,"t":5.0}\n', "message 4 (bump) has seq 7, expected 1: an event message was lost"),
    (b'{"type":"dance"}\n', "message 4: unknown type 'dance'"),
    (b"x" * 70000 + b"\n", "message 4: a line longer than 65536 bytes"),
])  # fmt: skip
def test_an_out_of_spec_message_ends_the_run_in_one_line(bad, said):
    with FakeRobot(script=[(5000, "goal", 100)], speed=10, bad=(3, bad)) as robot:
        world = world_at(robot.address)
        with pytest.raises(NcsError) as err:
            run_trials(world, Steady(), 1)
        world.close()
    line = str(err.value)
    assert "\n" not in line and line.startswith(robot.address) and said in line, line


def test_the_world_copies_each_reading():
    with FakeRobot(readings=lambda t: (t / 1000.0, 0.5, 0.25), speed=10) as robot:
        world = world_at(robot.address)
        world.clock(0)
        first = world.reset()
        again = world.observe()
        world.close()
    assert first is not again and np.array_equal(first, again) and first.dtype == np.float64
