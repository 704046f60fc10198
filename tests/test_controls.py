"""Continuous-valued actions (``turn = "controlled"``, ``roulette_controls``): the arena's turn at a
sharpness, the control the rules of [A] set, matching that ignores it, and the errors of a mismatched
scenario."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ncs_des.config.loading import load
from ncs_des.kernel.outcomes import StepContext
from ncs_des.plugins.builtin.controls import controls_of
from ncs_des.runs.build import build_run
from ncs_des.worlds.arena.config import ArenaConfig
from ncs_des.worlds.arena.physics import FIXED_SHARPNESS, FORWARD, LEFT, RIGHT, Arena
from ncs_des.worlds.arena.world import PhototaxisWorld
from ncs_des.worlds.check import check_world

from helpers import cli

REPO = Path(__file__).resolve().parents[1]
CONTINUOUS = REPO / "scenarios" / "phototaxis-continuous.toml"


def test_a_turn_at_a_sharpness_by_hand():
    """speed s, wheel base b: the inner wheel at s (1 - 2u), so forward s (1 - u) and turn 2 s u / b."""
    arena = Arena(ArenaConfig(kind="arena", turn="controlled"))
    s, b = arena.cfg.speed, arena.cfg.wheel_base
    assert arena.motion(LEFT, 0.0) == (s, 0.0)
    assert arena.motion(LEFT, 1.0) == (0.0, pytest.approx(2 * s / b))
    assert arena.motion(RIGHT, 0.5) == (pytest.approx(0.5 * s), pytest.approx(-s / b))
    assert arena.motion(LEFT, 7.0) == arena.motion(LEFT, 1.0) and arena.motion(FORWARD, 0.9) == (s, 0.0)
    assert arena.motion(LEFT, FIXED_SHARPNESS) == pytest.approx(arena.motion(LEFT))  # the fixed turn


def test_the_fixed_sharpness_drives_as_the_fixed_turn():
    poses = []
    for sharpness in (None, FIXED_SHARPNESS):
        arena = Arena(ArenaConfig(kind="arena"))
        for action in (LEFT, FORWARD, RIGHT, RIGHT):
            arena.drive(action, 30, sharpness)
        poses.append(np.array(arena.pose))
    assert poses[1] == pytest.approx(poses[0], abs=1e-12)


def test_the_controlled_arena_passes_the_world_checker():
    world = PhototaxisWorld(ArenaConfig(kind="arena", turn="controlled"))
    assert world.controls == 1
    check_world(world, PhototaxisWorld(ArenaConfig(kind="arena", turn="controlled")), steps=60)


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


def test_the_trial_records_its_mean_turn_sharpness():
    """Left at 0.5 for 0.1 s, right at 1.0 for 0.2 s, forward (whose sharpness counts for nothing) for 0.1 s:
    (0.5 x 100 + 1.0 x 200) / 300 ticks.  A trial with no turn records NaN."""
    import simpy

    world = PhototaxisWorld(ArenaConfig(kind="arena", turn="controlled"))
    env = simpy.Environment()
    world.reset()
    assert np.isnan(world.trial_extras()["turn_sharpness"])
    for action, u, ticks in ((LEFT, 0.5, 100), (RIGHT, 1.0, 200), (FORWARD, 0.9, 100)):
        out = world.advance(env, action, ticks, controls=(u,)).value
        assert out.duration == ticks
    assert world.trial_extras()["turn_sharpness"] == pytest.approx(250 / 300)
    assert "turn_sharpness" not in PhototaxisWorld(ArenaConfig(kind="arena")).trial_extras()
