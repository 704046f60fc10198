"""The worlds as Gymnasium environments (``ncs_des.envs``): registration, Gymnasium's own checker, known
readings and outcomes, truncation, seeded determinism, rendering and bad arguments."""

from __future__ import annotations

import math
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import ncs_des  # noqa: F401 - registers the environments (Gymnasium is imported already)
from ncs_des.envs import ENVS
from ncs_des.envs.maze import ANIMAT, CELL_PIXELS, COLOURS, MazeEnv
from ncs_des.worlds.grid.maps import FOOD


@pytest.mark.parametrize("env_id", sorted(ENVS))
def test_every_registered_env_passes_gymnasiums_checker(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the checker's warnings are failures too
        check_env(env.unwrapped)
    obs, _ = env.reset(seed=5)
    assert env.observation_space.contains(obs)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3


@pytest.mark.parametrize(
    "code",
    [
        "import ncs_des, gymnasium; gymnasium.make('ncs_des/Woods1-v0')",  # ncs_des first
        "import gymnasium, ncs_des; gymnasium.make('ncs_des/Phototaxis-v0')",  # Gymnasium first
        "import gymnasium; gymnasium.make('ncs_des.envs:ncs_des/Maze-v0', map='woods1')",  # Gymnasium's module: form
    ],
)
def test_gymnasium_make_finds_them_in_a_fresh_process(code):
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr


def test_importing_ncs_des_does_not_import_gymnasium():
    code = "import sys, ncs_des; print('gymnasium' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.stdout.strip() == "False", done.stderr


def test_a_known_reading_and_the_food_in_woods1():
    """Cell (0, 3) lies above the food (1, 3), in the toroidal 5x5 Woods1: N (4, 3), NE, E, SE blank, S food
    (11), SW tree (10), W, NW blank.  Moving S pays 1000 and terminates; the info says the food was 1 move away."""
    env = gym.make("ncs_des/Woods1-v0")
    obs, info = env.reset(seed=0, options={"cell": (0, 3)})
    assert obs.tolist() == [0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 0, 0, 0, 0, 0]
    assert info == {"cell": (0, 3), "distance": 1}
    _, reward, terminated, truncated, _ = env.step(4)
    assert (reward, terminated, truncated) == (1000.0, True, False)


def test_the_trial_limit_is_truncation_not_termination():
    """From (0, 0) with max_steps 2: W wraps to (0, 4), E comes back; the second move truncates."""
    env = MazeEnv(max_steps=2)
    env.reset(seed=0, options={"cell": (0, 0)})
    assert env.step(6)[2:4] == (False, False)
    _, reward, terminated, truncated, info = env.step(2)
    assert (reward, terminated, truncated, info["cell"]) == (0.0, False, True, (0, 0))


def test_a_seeded_env_repeats_itself():
    for env_id, kw in (("ncs_des/Woods1-v0", {}), ("ncs_des/Phototaxis-v0", {}),
                       ("ncs_des/Phototaxis-v0", {"arena": {"physics": "stepped"}})):  # fmt: skip
        runs = []
        for _ in range(2):
            env = gym.make(env_id, **kw)
            env.action_space.seed(11)
            trace = [env.reset(seed=4)[0].tolist()]
            for _ in range(12):
                obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
                trace.append((obs.tolist(), reward, terminated, truncated))
                if terminated or truncated:
                    trace.append(env.reset()[0].tolist())
            runs.append(trace)
        assert runs[0] == runs[1], env_id
    starts = {tuple(gym.make("ncs_des/Woods1-v0").reset(seed=s)[1]["cell"]) for s in range(20)}
    assert len(starts) > 3  # the seed draws the start cell


@pytest.mark.parametrize("physics", ["events", "stepped"])
def test_one_arena_step_is_one_action_until_a_timeout_bump_or_the_goal(physics):
    """Straight ahead from the start: two 5 s time-outs, then the lit bumper 2.4 s later (the robot
    starts in front of the unlit light facing the lit one).  A 7 s episode is truncated by its second step."""
    arena = {"physics": physics}
    env = gym.make("ncs_des/Phototaxis-v0", arena=arena)
    env.reset(seed=0)
    causes = [env.step(0) for _ in range(3)]
    assert [c[4]["cause"] for c in causes] == ["timeout", "timeout", "goal"]
    assert [c[4]["duration"] for c in causes[:2]] == [5.0, 5.0] and 0 < causes[2][4]["duration"] < 5.0
    assert causes[2][1:4] == (1000.0, True, False) and causes[0][1:4] == (0.0, False, False)
    if physics == "events":  # 2.2 - 0.2 - 0.12 - 0.37 = 1.51 m from the start, on its microsecond, less the 10 s
        goal = math.ceil(1.51 / 0.122 * 1_000_000) - 10_000_000
        assert causes[2][4]["duration"] == pytest.approx(goal / 1_000_000, abs=1e-9)
    short = gym.make("ncs_des/Phototaxis-v0", max_episode_seconds=7.0, max_action_seconds=5.0, arena=arena)
    short.reset(seed=0)
    assert short.step(0)[3] is False
    _, _, terminated, truncated, info = short.step(0)
    assert (terminated, truncated, info["cause"], info["time"]) == (False, True, "step_limit", 7.0)


def test_the_obstacle_env_has_the_ir_inputs_and_the_box():
    env = gym.make("ncs_des/PhototaxisObstacle-v0")
    assert env.observation_space.shape == (6,) and env.unwrapped.world.arena.box_present
    assert gym.make("ncs_des/Phototaxis-v0").observation_space.shape == (3,)


def test_the_maze_picture():
    env = MazeEnv(render_mode="rgb_array")
    env.reset(seed=0, options={"cell": (0, 0)})
    frame = env.render()
    assert frame.shape == (5 * CELL_PIXELS, 5 * CELL_PIXELS, 3)
    food = frame[1 * CELL_PIXELS + 3, 3 * CELL_PIXELS + 3]
    assert tuple(food) == COLOURS[FOOD] and tuple(frame[3, 3]) == ANIMAT
    assert MazeEnv().render() is None


def test_a_maze_from_a_text_map(tmp_path):
    (tmp_path / "line.txt").write_text("..F\n")
    env = gym.make("ncs_des/Maze-v0", map=str(tmp_path / "line.txt"), toroidal=False)
    obs, info = env.reset(seed=0, options={"cell": (0, 1)})
    assert info["distance"] == 1 and env.step(2)[1:3] == (1000.0, True)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: MazeEnv(render_mode="human"), "render_mode"),
        (lambda: MazeEnv(max_steps=0), "max_steps"),
        (lambda: gym.make("ncs_des/Phototaxis-v0", max_action_seconds=0.005, arena={"physics": "stepped"}),
         "max_action_ms"),  # 5 ms: not a whole number of the stepped arena's 10 ms physics steps
        (lambda: gym.make("ncs_des/Phototaxis-v0", max_action_seconds=0.0004), "max_action_ms"),  # 0 ms
        (lambda: gym.make("ncs_des/Phototaxis-v0", arena={"turn": "controlled"}), "controlled"),
    ],
)
def test_bad_arguments_are_one_line(make, message):
    with pytest.raises(ValueError) as err:
        make()
    assert message in str(err.value) and "\n" not in str(err.value)


def test_bad_actions_and_options():
    env = MazeEnv()
    with pytest.raises(RuntimeError):
        env.step(0)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(8)
    with pytest.raises(ValueError, match="not a blank cell"):
        env.reset(options={"cell": (1, 1)})
