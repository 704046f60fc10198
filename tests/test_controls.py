"""Continuous-valued actions (``turn = "controlled"``, ``roulette_controls``): the arena's turn at a
sharpness, the control the rules of [A] set, matching that ignores it, and the errors of a mismatched
scenario."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import simpy

from ncs_des.config.loading import load
from ncs_des.kernel.outcomes import Cause, StepContext
from ncs_des.kernel.trial import TrialStats, perform_lasting
from ncs_des.plugins.builtin.controls import controls_of
from ncs_des.runs.build import build_run
from ncs_des.worlds.arena.config import ArenaConfig
from ncs_des.worlds.arena.events import EventArena
from ncs_des.worlds.arena.physics import FIXED_SHARPNESS, FORWARD, LEFT, RIGHT, Arena
from ncs_des.worlds.arena.stepped import SteppedArena
from ncs_des.worlds.arena.world import PhototaxisWorld
from ncs_des.worlds.check import check_world

from helpers import cli

REPO = Path(__file__).resolve().parents[1]
CONTINUOUS = REPO / "scenarios" / "phototaxis-continuous.toml"
both = pytest.mark.parametrize("physics", ["events", "stepped"])


def make_arena(physics: str, **kw) -> Arena:
    cfg = ArenaConfig(kind="arena", physics=physics, **kw)
    return EventArena(cfg) if physics == "events" else SteppedArena(cfg)


def drive(arena: Arena, action: int, seconds: float, sharpness=None) -> None:
    """Drive ``action`` at ``sharpness`` for ``seconds`` in either arena (in open space: no contact)."""
    if isinstance(arena, SteppedArena):
        steps = round(seconds * 1000 / arena.dt_ms)
        assert arena.drive(action, steps, sharpness) == (steps, None)
    else:
        assert isinstance(arena, EventArena)
        assert arena.start(*arena.motion(action, sharpness))[0] > seconds
        arena.stop(seconds)


@both
def test_a_turn_at_a_sharpness_by_hand(physics):
    """speed s, wheel base b: the inner wheel at s (1 - 2u), so forward s (1 - u) and turn 2 s u / b."""
    arena = make_arena(physics, turn="controlled")
    s, b = arena.cfg.speed, arena.cfg.wheel_base
    assert arena.motion(LEFT, 0.0) == (s, 0.0)
    assert arena.motion(LEFT, 1.0) == (0.0, pytest.approx(2 * s / b))
    assert arena.motion(RIGHT, 0.5) == (pytest.approx(0.5 * s), pytest.approx(-s / b))
    assert arena.motion(LEFT, 7.0) == arena.motion(LEFT, 1.0) and arena.motion(FORWARD, 0.9) == (s, 0.0)
    assert arena.motion(LEFT, FIXED_SHARPNESS) == pytest.approx(arena.motion(LEFT))  # the fixed turn


@both
def test_the_fixed_sharpness_drives_as_the_fixed_turn(physics):
    poses = []
    for sharpness in (None, FIXED_SHARPNESS):
        arena = make_arena(physics)
        for action in (LEFT, FORWARD, RIGHT, RIGHT):
            drive(arena, action, 0.3, sharpness)
        poses.append(np.array(arena.pose))
    assert poses[1] == pytest.approx(poses[0], abs=1e-12)


@both
def test_the_controlled_arena_passes_the_world_checker(physics):
    cfg = ArenaConfig(kind="arena", turn="controlled", physics=physics)
    world = PhototaxisWorld(cfg)
    assert world.controls == 1
    check_world(world, PhototaxisWorld(cfg), steps=60)


def continuous_learner():
    loaded = load(CONTINUOUS, ["learner.population=20"])
    world, _, learner = build_run(loaded, 0)
    return world, learner


def one_node_rules(learner, rows, x, outputs):
    """Rules whose only connected node is centred on x (phi 1): their outputs are ``outputs`` (k, 4)."""
    g = learner.pop.genes
    g["centres"][rows] = x
    g["spreads"][rows] = 1.0
    g["w_out"][rows] = 0.0
    g["w_out"][rows, :, 0] = outputs
    learner.pop.hidden[rows] = 1


def test_the_control_is_the_offset_plus_the_weighted_mean_over_the_action_set():
    """Control outputs 0.1, 0.3, 0.9 at fitness 1, 2, 1: mean 1.6 / 4 = 0.4; + 0.25 = 0.65. All at 0.9: clipped to 1."""
    _, learner = continuous_learner()
    x = np.array([1.0, 2.0, 3.0])
    rows = np.array([3, 7, 11])
    one_node_rules(learner, rows, x, [[0, 0.5, 0, 0.1], [0, 0.5, 0, 0.3], [0, 0.5, 0, 0.9]])
    f = np.array([1.0, 2.0, 1.0])
    assert controls_of(learner, rows, x, f, 0.25) == pytest.approx((0.65,))
    assert controls_of(learner, rows, x, np.zeros(3), 0.0) == pytest.approx(((0.1 + 0.3 + 0.9) / 3,))
    one_node_rules(learner, rows, x, [[0, 0.5, 0, 0.9]] * 3)
    assert controls_of(learner, rows, x, f, 0.25) == (1.0,)
    assert controls_of(learner, rows[:0], x, f[:0], 0.25) == (0.25,)


def test_matching_ignores_the_control_output():
    """Action outputs (0.05, 0.2, 0.1), control 5: advocates action 1.  Action outputs all <= the 0.1 threshold,
    control 5: no match."""
    _, learner = continuous_learner()
    x = np.array([1.0, 2.0, 3.0])
    one_node_rules(learner, np.array([0, 1]), x, [[0.05, 0.2, 0.1, 5.0], [0.05, 0.1, 0.0, 5.0]])
    assert learner.advocacy(np.array([0, 1]), x[None])[0].tolist() == [1, -1]


def test_selection_sets_the_control_of_the_chosen_action():
    world, learner = continuous_learner()
    x = world.reset()
    ctx = learner.decide(x)
    a = ctx.action
    fitness = learner.pop.fitness[ctx.action_set]
    assert ctx.controls == pytest.approx(controls_of(learner, ctx.action_set, x, fitness, 0.25))
    ctx2 = StepContext(x)
    assert ctx2.controls is None and a in range(3)


def plain_selection(tmp_path) -> Path:
    """The continuous scenario with the plain ``roulette`` (and so no [params.roulette_controls])."""
    text = CONTINUOUS.read_text().replace('select_action = "roulette_controls"', 'select_action = "roulette"')
    text = text.replace("[params.roulette_controls]\noffset = 0.25", "")
    assert "roulette_controls" not in text.split("title")[1]
    path = tmp_path / "plain.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("sets", "expected"),
    [
        ((), 'world.turn = "controlled": every action needs a turn sharpness'),
        (("world.turn=fixed",), "the world takes 0 controls"),
        (("params.any_positive.controls=0",), "the rules have 0 control outputs"),
    ],
)
def test_a_mismatched_scenario_is_one_line(tmp_path, sets, expected):
    args = [a for s in sets for a in ("--set", s)]
    scenario = plain_selection(tmp_path) if not sets else CONTINUOUS
    bad = cli(
        tmp_path, "run", scenario, "-o", "x.h5", "--no-progress", "--set", "run.runs=1", "--set", "run.trials=2", *args
    )
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1 and expected in bad.stderr, bad.stderr


class Samples:
    """A learner stand-in for ``perform_lasting``: keeps the action at its first ``keep`` samples, then drops it."""

    def __init__(self, keep: int):
        self.keep = keep

    def continue_action(self, ctx, x) -> bool:
        self.keep -= 1
        return self.keep >= 0


def run_actions(world, plan) -> list:
    """Run ``(action, sharpness, sample periods)`` one after another in one trial of ``world``
    (each dropped at the sample ending it); the outcomes."""
    env, stats, outs = simpy.Environment(), TrialStats(0, True, 0, None), []
    for action, u, periods in plan:
        ctx = StepContext(world.observe())
        ctx.action, ctx.controls = action, (u,)
        out = yield_value(env, perform_lasting(env, world, Samples(periods - 1), ctx, stats))
        stats.performed(out, ctx)
        outs.append(out)
    return outs


def yield_value(env, generator):
    proc = env.process(generator)
    env.run(until=proc)
    return proc.value


@both
def test_the_trial_records_its_mean_turn_sharpness(physics):
    """Left at 0.5 for 0.1 s, right at 1.0 for 0.2 s, forward (whose sharpness counts for nothing) for 0.1 s:
    (0.5 x 0.1 + 1.0 x 0.2) / 0.3 s.  A trial with no turn records NaN."""
    world = PhototaxisWorld(ArenaConfig(kind="arena", turn="controlled", physics=physics))
    world.reset()
    assert np.isnan(world.trial_extras()["turn_sharpness"])
    world.reset()
    outs = run_actions(world, ((LEFT, 0.5, 1), (RIGHT, 1.0, 2), (FORWARD, 0.9, 1)))
    period = world.sample_ticks
    assert [(o.cause, o.duration) for o in outs] == [(Cause.DROPPED, n * period) for n in (1, 2, 1)]
    assert world.trial_extras()["turn_sharpness"] == pytest.approx(0.25 / 0.3)
    assert "turn_sharpness" not in PhototaxisWorld(ArenaConfig(kind="arena", physics=physics)).trial_extras()


@both
def test_a_turn_at_sharpness_zero_after_forward_counts_as_a_turn(physics):
    """Forward for 0.1 s, then left at sharpness 0 (its wheels as forward's) for 0.1 s, then left at 1.0
    for 0.1 s: the trial's turns are 0.1 s at 0 and 0.1 s at 1, a mean of 0.5, whichever physics."""
    world = PhototaxisWorld(ArenaConfig(kind="arena", turn="controlled", physics=physics))
    world.reset()
    run_actions(world, ((FORWARD, 0.9, 1), (LEFT, 0.0, 1), (LEFT, 1.0, 1)))
    assert world.trial_extras()["turn_sharpness"] == pytest.approx(0.5)
