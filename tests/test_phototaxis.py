"""The arena as a kernel world: events of a running action, changes, histories -- in both physics
(``physics = "events"``, the default, one tick a microsecond; ``"stepped"``, one tick a millisecond),
each with its own expectation where they differ: the event arena's contacts fall on the first whole
microsecond at or after their exact time, the stepped arena's within a physics step."""

from __future__ import annotations

import math
from pathlib import Path

import h5py
import numpy as np
import pytest
import simpy

from ncs_des import analysis
from ncs_des.config.loading import load
from ncs_des.kernel.outcomes import Cause, StepContext
from ncs_des.kernel.simulation import Observers, Plan, simulate
from ncs_des.kernel.trial import TrialStats, perform_lasting
from ncs_des.plugins.hookspecs import hookimpl
from ncs_des.runs.build import execute
from ncs_des.runs.runner import run_scenario
from ncs_des.worlds.arena import FORWARD, LEFT, RIGHT, ArenaConfig, PhototaxisWorld

from helpers import InertAgent

BUMP, DROPPED, GOAL, STEP_LIMIT, TIMEOUT = Cause.BUMP, Cause.DROPPED, Cause.GOAL, Cause.STEP_LIMIT, Cause.TIMEOUT


SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
PHYSICS = ("events", "stepped")
both = pytest.mark.parametrize("physics", PHYSICS)


def world(physics="events", **cfg) -> PhototaxisWorld:
    w = PhototaxisWorld(ArenaConfig(kind="arena", physics=physics, **cfg))
    w.reset()
    return w


def microseconds(seconds: float) -> int:
    """The event arena's tick for a contact ``seconds`` away: the first whole microsecond at or after it."""
    return math.ceil(seconds * 1_000_000)


class Decider:
    """A learner stand-in for ``perform_lasting``: continues while ``keep`` says so."""

    covers = ga_events = 0

    def __init__(self, keep=True):
        self.keep = keep
        self.samples = 0

    def continue_action(self, ctx, x):
        self.samples += 1
        return self.keep


def run_one(w, action, learner):
    """Run one action to its end in a fresh environment; (outcome, env, counts)."""
    env = simpy.Environment()
    ctx = StepContext(w.observe())
    ctx.action = action
    stats = TrialStats(0, True, 0, learner)
    proc = env.process(perform_lasting(env, w, learner, ctx, stats))
    env.run()
    return proc.value, env, {"samples": stats.causes[Cause.SENSOR_SAMPLE]}


@both
def test_bump_interrupts_the_action_and_the_robot_reverses(physics):
    w = world(physics, max_action_ms=20000)
    r = w.cfg.robot_radius
    w.arena.set_pose(1.1, 0.85, math.pi / 2)  # facing the north wall, 0.85 - r away
    outcome, env, counts = run_one(w, FORWARD, Decider(keep=True))
    assert outcome.cause == BUMP and not outcome.terminated and outcome.reward == 0.0
    x, y, heading = w.arena.pose
    gap = w.cfg.height - y - r  # the robot's edge to the wall
    assert gap == pytest.approx(w.cfg.bump_reverse, abs=0.01)
    assert heading == pytest.approx(math.pi / 2, abs=1e-6)
    drive = (w.cfg.height - 0.85 - r) / w.cfg.speed  # seconds to reach the wall
    back = w.cfg.bump_reverse / w.cfg.speed  # seconds to reverse (at least: it may stop and back off)
    assert outcome.duration / w.TICKS_PER_SECOND == pytest.approx(drive + back, rel=0.05)
    assert env.now == outcome.duration  # the reverse is inside the event
    assert counts["samples"] == int(drive * 1000) // w.cfg.sample_period_ms  # sampled every 100 ms until the bump


def test_an_event_bump_and_its_reversal_end_on_their_microseconds():
    """0.85 - 0.12 = 0.73 m from the north wall at 0.122 m/s, then 0.1 m back: each on the first
    whole microsecond at or after its exact time; the robot stands exactly 0.1 m from touching."""
    w = world(max_action_ms=20000)
    w.arena.set_pose(1.1, 0.85, math.pi / 2)
    outcome, env, counts = run_one(w, FORWARD, Decider(keep=True))
    assert outcome.cause == BUMP and outcome.duration == microseconds(0.73 / 0.122) + microseconds(0.1 / 0.122)
    assert env.now == outcome.duration and counts["samples"] == 59  # 5.98 s: samples at 0.1 .. 5.9 s
    assert w.arena.pose == pytest.approx((1.1, 1.7 - 0.12 - 0.1, math.pi / 2), abs=1e-12)


@both
def test_action_times_out_at_its_maximum_duration(physics):
    w = world(physics, max_action_ms=300)
    w.arena.set_pose(0.6, 0.85, 0.0)  # open space ahead
    outcome, env, counts = run_one(w, FORWARD, Decider(keep=True))
    ticks = 3 * w.TICKS_PER_SECOND // 10  # 300 ms
    assert outcome.cause == TIMEOUT and outcome.duration == ticks and env.now == ticks
    assert counts["samples"] == 2  # at 100 and 200 ms; the third stretch ends at the limit


@both
def test_drop_at_the_first_sample(physics):
    w = world(physics)
    w.arena.set_pose(0.6, 0.85, 0.0)
    learner = Decider(keep=False)
    outcome, env, _ = run_one(w, FORWARD, learner)
    assert outcome.cause == DROPPED and outcome.duration == w.sample_ticks and learner.samples == 1


@both
def test_goal_pays_and_the_turnaround_is_not_the_trials_time(physics):
    w = world(physics, first_lit=1)
    lx, ly = w.arena.light_positions[1]
    w.arena.set_pose(lx - w.cfg.bumper_radius - w.cfg.robot_radius - 0.05, ly, 0.0)  # 5 cm short of the lit bumper
    outcome, env, _ = run_one(w, FORWARD, Decider(keep=True))
    assert outcome.cause == GOAL and outcome.terminated and outcome.reward == w.cfg.reward
    step = w.cfg.physics_dt_ms if physics == "stepped" else 1  # a contact is within a physics step, or exact
    assert outcome.duration == pytest.approx(0.05 / w.cfg.speed * w.TICKS_PER_SECOND, abs=2 * step)
    assert env.now > outcome.duration  # the reverse-and-turn ran on the clock after the goal
    assert w.arena.lit == 0


def test_the_event_goal_and_its_turnaround_end_on_their_microseconds():
    """5 cm to the lit bumper's apex; then 0.1 m back and half a turn, pi x 0.1 / (2 x 0.122) s."""
    w = world(first_lit=1)
    lx, ly = w.arena.light_positions[1]
    w.arena.set_pose(lx - 0.2 - 0.12 - 0.05, ly, 0.0)
    outcome, env, _ = run_one(w, FORWARD, Decider(keep=True))
    assert outcome.cause == GOAL and outcome.duration == microseconds(0.05 / 0.122)
    assert env.now - outcome.duration == microseconds(0.1 / 0.122 + math.pi * 0.1 / (2 * 0.122))
    assert w.arena.pose == pytest.approx((lx - 0.2 - 0.12 - 0.1, ly, -math.pi), abs=1e-12) or w.arena.pose == (
        pytest.approx((lx - 0.2 - 0.12 - 0.1, ly, math.pi), abs=1e-12))  # facing west: +-pi


@both
def test_trial_time_limit_ends_the_action(physics):
    w = world(physics, max_trial_seconds=0.25, max_action_ms=5000)
    w.arena.set_pose(0.6, 0.85, 0.0)
    outcome, env, _ = run_one(w, FORWARD, Decider(keep=True))
    assert outcome.cause == STEP_LIMIT and outcome.duration == w.TICKS_PER_SECOND // 4


class Cycles(InertAgent):
    """An agent whose decisions do not depend on the samples: the actions in turn, each kept at
    every sample until a bump, the goal or its time-out ends it."""

    ACTIONS = (FORWARD, LEFT, FORWARD, RIGHT, RIGHT)

    def __init__(self):
        self.k = 0

    def decide(self, x, explore, trial, time):
        ctx = StepContext(x)
        ctx.action = self.ACTIONS[self.k % len(self.ACTIONS)]
        ctx.match = ctx.match_actions = ctx.action_set = np.empty(0, dtype=np.int64)
        self.k += 1
        return ctx


@pytest.mark.parametrize("box", [False, True])
def test_the_event_arenas_contacts_do_not_depend_on_where_the_samples_fall(box):
    """Whatever the sample period (where the kernel cuts an action's stretches), the event arena
    meets each contact at the same tick and leaves the robot at the same pose, bit for bit: a
    sample only evaluates the motion, it does not change it."""
    runs = []
    for period in (100, 30, 7):
        w = PhototaxisWorld(ArenaConfig(kind="arena", box=box, ir=box, sample_period_ms=period, max_action_ms=700,
                                        max_trial_seconds=25.0))  # fmt: skip
        got = []
        observers = Observers(trial_end=lambda learner, record, got=got: got.append(dict(record)))
        env = simulate(w, Cycles(), Plan(trials=3, max_steps_per_trial=400), observers=observers)
        keys = ("steps", "duration", "bumps", "timeouts", "reached", "reward")
        trials = [tuple(r[k] for k in keys) + (r["trajectory"][-1].tobytes(),) for r in got]
        runs.append((trials, env.now, w.arena.pose))
    assert runs[0][0][0][2] > 0  # bumps on the way
    assert runs[1] == runs[0] and runs[2] == runs[0]


# -------------------------------------------------------------- changes
class Watcher:
    """Observer: at each trial end, what the learner is given and what the sensors read."""

    name = "watcher"

    def __init__(self):
        self.seen = []
        self.world = None

    @hookimpl
    def ncs_run_start(self, learner, world, run_index):
        self.world = world

    @hookimpl
    def ncs_trial_end(self, learner, record):
        self.seen.append((record["trial"], self.world.observe(), self.world.arena.light_readings()))


def test_sensor_swap_takes_effect_at_its_trial():
    loaded = load(
        SCENARIOS / "phototaxis-swap.toml",
        ["run.trials=4", "changes.0.at_trial=2", "learner.population=60", "world.max_trial_seconds=20"],
    )
    watcher = Watcher()
    execute(loaded, 0, [watcher])
    for trial, given, raw in watcher.seen:
        expected = raw if trial < 2 else raw[[2, 1, 0]]
        assert np.array_equal(given, expected), trial
    assert any(not np.array_equal(raw, raw[[2, 1, 0]]) for _, _, raw in watcher.seen[2:])  # a swap that shows


@both
def test_arena_change_kinds_apply(physics):
    w = world(physics)
    w.arena.set_pose(0.5, 0.85, 0.0)
    far = w.arena.ir_distances()[1]
    w.apply_change(make_change("set_box", present=True))
    near = w.arena.ir_distances()[1]
    assert near < far  # the box is now in front
    w.apply_change(make_change("set_lit", light=0))
    assert w.arena.lit == 0
    with pytest.raises(Exception, match="input 7 does not exist"):
        w.apply_change(make_change("swap_inputs", inputs=[0, 7]))


def make_change(kind, **fields):
    from ncs_des.config.scenario import validate_scenario

    s = validate_scenario(
        {
            "world": {"kind": "arena"},
            "run": {"trials": 5, "exploit_trials": 0},
            "changes": [{"kind": kind, "at_trial": 1, **fields}],
        }
    )
    return s.changes[0]


# -------------------------------------------------------------- histories
@both
def test_history_of_a_short_arena_run(tmp_path, physics):
    over = [
        f"world.physics={physics}",
        "run.trials=6",
        "run.runs=1",
        "learner.population=60",
        "world.max_trial_seconds=30",
        "record.trajectory_every=5",
    ]
    out = run_scenario(load(SCENARIOS / "phototaxis.toml", over), tmp_path / "p.h5")
    with h5py.File(out, "r") as f:
        assert 5 < f.attrs["optimal_time"] < 30
        g = f["runs/0"]
        assert g.attrs["wall_seconds"] > 0
        t = g["trials"]
        for name in ("time_to_goal", "bumps", "timeouts", "mean_hidden", "reached", "actions", "drops"):
            assert t[name].shape == (6,), name
        # the time limit stops new stretches; a bump's reverse may run past it
        reverse = load(SCENARIOS / "phototaxis.toml").config.world.bump_reverse / 0.1  # s, at >= 0.1 m/s
        assert (t["time_to_goal"][()] <= 30.0 + reverse).all()
        assert sorted(g["trajectories"]) == ["0", "5"]
        path = g["trajectories/5"][()]
        assert path.shape[1] == 4 and path[0, 0] == 0.0
        assert path[-1, 0] == t["time_to_goal"][5]  # the log ends when the trial does, in the same seconds
    assert analysis.trajectory_trials(out, 0) == [0, 5]


@pytest.mark.parametrize("physics", ["events", pytest.param("stepped", marks=pytest.mark.slow)])
def test_same_seed_same_arena_history(tmp_path, physics):
    over = [f"world.physics={physics}", "run.trials=5", "run.runs=1", "learner.population=60",
            "world.max_trial_seconds=30"]
    a = run_scenario(load(SCENARIOS / "phototaxis.toml", over), tmp_path / "a.h5")
    b = run_scenario(load(SCENARIOS / "phototaxis.toml", over), tmp_path / "b.h5")
    for name in ("time_to_goal", "bumps", "mean_fitness", "actions"):
        assert np.array_equal(analysis.trials(a, name), analysis.trials(b, name), equal_nan=True), name


@pytest.mark.slow
def test_cli_plots_an_arena_history_and_refuses_a_missing_trajectory(tmp_path):
    from helpers import assert_usage_error, cli

    scenario = SCENARIOS / "phototaxis.toml"
    sets = ["--set", "run.trials=4", "--set", "run.runs=1", "--set", "learner.population=60",
            "--set", "world.max_trial_seconds=20", "--set", "record.trajectory_every=2"]  # fmt: skip
    done = cli(tmp_path, "run", scenario, "-o", "p.h5", "--no-progress", *sets)
    assert done.returncode == 0, done.stderr
    assert "x real time" in done.stdout and "scripted optimum" in done.stdout
    plotted = cli(tmp_path, "plot", "p.h5", "--trajectory", "2", "-o", "figs")
    assert plotted.returncode == 0, plotted.stderr
    names = sorted(p.name for p in (tmp_path / "figs").iterdir())
    assert names == sorted(
        ["p-time.png", "p-mu.png", "p-match.png", "p-hidden.png", "p-arena.png", "p-arena-run0-trial2.png"]
    )
    assert_usage_error(cli(tmp_path, "plot", "p.h5", "--trajectory", "1", "-o", "figs"))
    (tmp_path / "q.h5").write_bytes((tmp_path / "p.h5").read_bytes())
    both = cli(tmp_path, "plot", "p.h5", "q.h5", "-o", "cmp")
    assert both.returncode == 0, both.stderr  # two arena histories: their time to goal too
    assert {f"p-vs-q-{n}.png" for n in ("steps", "mean_match_size", "time_to_goal")} <= {
        p.name for p in (tmp_path / "cmp").iterdir()
    }


@pytest.mark.parametrize("physics", [
    pytest.param("events", marks=pytest.mark.xfail(strict=True, reason=(
        "event arena bug: with bump_reverse = 0 a robot pressed against a wall meets it again at once in every "
        "action (0 ticks, the heading unchanged): it can never turn away and simulated time stands still"))),
    "stepped",
])  # fmt: skip
def test_a_robot_pressed_against_a_wall_without_a_reversal_can_still_turn_away(physics):
    """bump_reverse = 0: the robot bumps head-on into the south wall and stays touching it.  A
    left turn then still turns it (the stepped arena: a physics step's rotation per action)
    and takes time; in the event arena each turn is a contact at once, of 0 ticks."""
    w = world(physics, bump_reverse=0.0)
    w.arena.set_pose(1.1, 0.12 + 0.05, -math.pi / 2)  # 5 cm from the south wall, facing it
    outcome, _, _ = run_one(w, FORWARD, Decider(keep=True))
    assert outcome.cause == BUMP
    heading = w.arena.pose[2]
    outcomes = [run_one(w, LEFT, Decider(keep=True))[0] for _ in range(3)]
    assert all(o.duration > 0 for o in outcomes), outcomes
    assert w.arena.pose[2] > heading  # turned counter-clockwise, away from the wall
