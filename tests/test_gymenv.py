"""Any Gymnasium environment as a world (``kind = "gymnasium"``): the encodings by hand, outcomes and
causes on FrozenLake's known map, the world contract, unsupported spaces and ids refused in one line,
and NCS solving FrozenLake 4x4 in a short run."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import simpy

from ncs_des import analysis
from ncs_des.errors import ScenarioError
from ncs_des.kernel.outcomes import Cause
from ncs_des.worlds.check import check_world
from ncs_des.worlds.gymenv import Encoder, GymConfig, GymWorld

from helpers import cli

REPO = Path(__file__).resolve().parents[1]
LEFT, DOWN, RIGHT, UP = range(4)  # FrozenLake's actions


def world(**keys):
    cfg = GymConfig(kind="gymnasium", **{"id": "FrozenLake-v1", "kwargs": {"is_slippery": False}, **keys})
    return GymWorld.from_config(cfg, None, np.random.default_rng(0))


def act(w, action):
    env = simpy.Environment()
    event = w.perform(env, action)
    env.run(event)
    return event.value


def test_frozenlake_by_hand():
    """SFFF / FHFH / FFFH / HFFG.  The start is cell 0 (one-hot); down, down, right, right, down, right reaches
    the goal in 6 moves, paying 1 x reward_scale; down, right falls into the hole (1, 1): terminated, unpaid."""
    w = world(reward_scale=1000.0, optimal_steps=6)
    assert (w.n_inputs, w.n_actions, w.optimum()) == (16, 4, {"optimal_steps": 6.0})
    x = w.reset()
    assert x.tolist() == [1.0] + [0.0] * 15 and not x.flags.writeable
    outs = [act(w, a) for a in (DOWN, DOWN, RIGHT, RIGHT, DOWN, RIGHT)]
    assert [o.cause for o in outs[:5]] == [Cause.ACTION_END] * 5 and outs[5].cause is Cause.GOAL
    assert (outs[5].reward, outs[5].terminated) == (1000.0, True) and w.observe()[15] == 1.0
    w.reset()
    act(w, DOWN)
    hole = act(w, RIGHT)
    assert (hole.reward, hole.terminated, hole.cause) == (0.0, True, Cause.GOAL) and w.observe()[5] == 1.0


def test_truncation_is_the_step_limit():
    w = world(kwargs={"is_slippery": False, "max_episode_steps": 3})
    w.reset()
    outs = [act(w, LEFT) for _ in range(3)]  # against the west edge: stays on the start
    assert [o.cause for o in outs] == [Cause.ACTION_END, Cause.ACTION_END, Cause.STEP_LIMIT]
    assert not outs[2].terminated


def test_box_and_bits_encodings_by_hand():
    box = gym.spaces.Box(np.array([-1.0, 0.0]), np.array([1.0, 10.0]), dtype=np.float64)
    assert Encoder(box)(np.array([0.5, 2.5])).tolist() == [0.75, 0.25]
    assert Encoder(box)(np.array([3.0, -1.0])).tolist() == [1.0, 0.0]  # clipped
    assert Encoder(box, (0.0, 4.0))(np.array([1.0, 3.0])).tolist() == [0.25, 0.75]  # one declared range for all
    assert Encoder(box, [(0.0, 2.0), (0.0, 4.0)])(np.array([1.0, 1.0])).tolist() == [0.5, 0.25]
    assert Encoder(gym.spaces.MultiBinary(3))(np.array([1, 0, 1], dtype=np.int8)).tolist() == [1.0, 0.0, 1.0]
    assert Encoder(gym.spaces.Discrete(3, start=5))(6).tolist() == [0.0, 1.0, 0.0]


def test_cartpoles_infinite_bounds_need_a_declared_range():
    with pytest.raises(ScenarioError, match="box_range: the observation space .* has an infinite bound"):
        world(id="CartPole-v1", kwargs={})
    w = world(id="CartPole-v1", kwargs={}, box_range=[(-2.4, 2.4), (-3, 3), (-0.21, 0.21), (-3.5, 3.5)])
    assert w.n_inputs == 4 and 0.4 < w.reset()[0] < 0.6  # the cart starts near the centre
    with pytest.raises(ScenarioError, match="3 pairs for a Box of 4 values"):
        world(id="CartPole-v1", kwargs={}, box_range=[(0, 1)] * 3)


def test_the_world_contract_holds():
    check_world(world(), world(), steps=80)


@pytest.mark.parametrize(
    ("keys", "expected"),
    [
        ({"id": "Pendulum-v1", "kwargs": {}}, "has the action space Box"),
        ({"id": "NoSuchEnv-v0", "kwargs": {}}, "is not a registered Gymnasium environment"),
        ({"id": "no_such_module:Foo-v0", "kwargs": {}}, "a module it needs is not installed"),
        ({"kwargs": {"not_a_key": 1}}, "kwargs: 'FrozenLake-v1' does not take them"),
    ],
)
def test_unsupported_envs_are_refused_in_one_line(keys, expected):
    with pytest.raises(ScenarioError) as err:
        world(**keys)
    assert expected in str(err.value) and "\n" not in str(err.value)


def test_an_unsupported_observation_space_names_it():
    space = gym.spaces.Dict({"a": gym.spaces.Discrete(2)})
    with pytest.raises(ScenarioError, match="observation space Dict.* is not supported"):
        Encoder(space)


def test_the_command_line_names_the_scenario_file(tmp_path):
    bad = cli(tmp_path, "validate", REPO / "scenarios" / "frozenlake.toml", "--set", "world.id=NoSuchEnv-v0")
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
    assert "frozenlake.toml" in bad.stderr and "NoSuchEnv-v0" in bad.stderr


@pytest.mark.slow
def test_ncs_solves_frozenlake_4x4_in_a_short_run(tmp_path):
    """1,400 learning trials: every one of the 100 exploit trials takes the 6-step shortest path."""
    sets = ["--set", "run.trials=1500", "--set", "run.exploit_trials=100", "--set", "run.runs=1", "--no-progress"]
    done = cli(tmp_path, "run", REPO / "scenarios" / "frozenlake.toml", "-o", "fl.h5", *sets)
    assert done.returncode == 0, done.stderr
    steps, reward = analysis.trials(tmp_path / "fl.h5", "steps"), analysis.trials(tmp_path / "fl.h5", "reward")
    exploit = analysis.trials(tmp_path / "fl.h5", "exploit") > 0
    assert (steps[exploit] == 6).all() and (reward[exploit] == 1000.0).all()
    assert "steps per episode: learning" in done.stdout and "exploit 6.00, optimum 6.000" in done.stdout
    assert "steps to food" not in done.stdout  # a Gymnasium world has no food
    again = cli(tmp_path, "run", REPO / "scenarios" / "frozenlake.toml", "-o", "again.h5", *sets)
    assert again.returncode == 0
    assert np.array_equal(analysis.trials(tmp_path / "again.h5", "steps"), steps)  # seeded: the same history
