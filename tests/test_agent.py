"""``NCSAgent`` in a user's own Gymnasium loop: the same trials as the ``gymnasium`` world under the kernel,
bit for bit, and the shipped example."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from ncs_des import analysis
from ncs_des.agent import NCSAgent, env_seed
from ncs_des.config.loading import load
from ncs_des.runs.runner import run_scenario

REPO = Path(__file__).resolve().parents[1]
SCENARIO = REPO / "scenarios" / "frozenlake.toml"


def test_the_agent_loop_is_the_kernels_run_bit_for_bit(tmp_path):
    """The world seeds its environment's first reset from the run's world stream; seeding a plain loop's
    first reset the same way, the agent (the learner stream of the same run) takes the same actions."""
    over = ["run.trials=300", "run.exploit_trials=0", "run.runs=1"]
    path = run_scenario(load(SCENARIO, over), tmp_path / "fl.h5")
    kernel_steps = analysis.trials(path, "steps")[0]
    kernel_reward = analysis.trials(path, "reward")[0]
    seed = env_seed(load(SCENARIO).config.run.seed, 0)
    env = gym.make("FrozenLake-v1", map_name="4x4", is_slippery=False)
    agent = NCSAgent(SCENARIO, env.observation_space, env.action_space)
    steps, rewards, n = [], [], 0
    obs, _ = env.reset(seed=seed)
    while len(steps) < 300:
        obs, reward, terminated, truncated, _ = env.step(agent.act(obs))
        agent.learn(reward, terminated, truncated, obs)
        n += 1
        if terminated or truncated:
            steps.append(n)
            rewards.append(reward * 1000.0)
            n = 0
            obs, _ = env.reset()
    assert agent.trial == 300 and steps == kernel_steps.tolist() and rewards == kernel_reward.tolist()
    snap = analysis.snapshots(path, 0)
    assert np.array_equal(snap["fitness"][-1], agent.learner.pop.fitness)  # the rule-base too


@pytest.mark.slow
def test_the_example_learns_frozenlake():
    done = subprocess.run([sys.executable, str(REPO / "examples" / "gymnasium_agent.py"), "1500"],
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "steps [6, 6, 6, 6, 6, 6, 6, 6, 6, 6, 6, 6, 6, 6, 6, 6, 6, 6, 6, 6], goal reached in 20 of 20" in done.stdout


def test_the_agent_refuses_a_continuous_action_space_and_learning_before_acting():
    env = gym.make("FrozenLake-v1")
    with pytest.raises(ValueError, match="Discrete"):
        NCSAgent(SCENARIO, env.observation_space, gym.spaces.Box(-1.0, 1.0, (1,)))
    with pytest.raises(RuntimeError, match="act"):
        NCSAgent(SCENARIO, env.observation_space, env.action_space).learn(0.0, False, False)
