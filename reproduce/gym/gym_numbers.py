"""Print the numbers of docs/beyond.md, "Gymnasium environments" (issue 15), from histories:

    .venv/bin/python reproduce/gym/gym_numbers.py NAME=FILE.h5 ...
    .venv/bin/python reproduce/gym/gym_numbers.py random=CartPole-v1      # uniform random actions, 10,000 episodes

Per history and run, where the scenario declares an optimum (FrozenLake): the share of exploit trials that
reached the goal (reward > 0), the mean steps of the exploit trials and of those that reached it, against
the optimum; and the share of learning trials reaching the goal per 500-trial block (mean of the runs).
Where it declares none (CartPole, where every step pays): the mean episode length over the learning
trials per run and per 500-episode block (mean of the runs), and over the exploit trials per run.
Then each history's run time: its runs' ``wall_seconds``, summed.
"""

import argparse

import numpy as np

from ncs_des import analysis as an


def report(name: str, path: str) -> None:
    steps, reward = an.trials(path, "steps"), an.trials(path, "reward")
    exploit = an.trials(path, "exploit") > 0
    optimum = an.summary(path)["optimal_steps"]
    if np.isnan(optimum):
        return lengths(name, steps, exploit)
    ok = reward > 0
    share = [float(ok[r][exploit[r]].mean()) for r in range(len(steps))]
    mean = [float(steps[r][exploit[r]].mean()) for r in range(len(steps))]
    goal = [float(steps[r][exploit[r] & ok[r]].mean()) if (exploit[r] & ok[r]).any() else None
            for r in range(len(steps))]
    learning = ~exploit[0]
    blocks = ok[:, learning].reshape(len(steps), -1, 500).mean(axis=(0, 2)) if learning.sum() % 500 == 0 else []
    print(f"{name}: optimum {optimum}; exploit trials reaching the goal, per run {np.round(share, 3).tolist()} "
          f"(runs at 100%: {sum(s == 1.0 for s in share)} of {len(share)}); exploit steps per run "
          f"{np.round(mean, 2).tolist()}; of those reaching the goal "
          f"{[None if g is None else round(g, 2) for g in goal]}; "
          f"learning trials reaching the goal per 500 {np.round(blocks, 3).tolist()}")  # fmt: skip


def run_time(name: str, path: str) -> None:
    with an.opened(path) as f:
        walls = [float(f["runs"][r].attrs["wall_seconds"]) for r in f["runs"]]
    print(f"{name}: run time {sum(walls):.1f} s (wall_seconds summed over {len(walls)} runs)")


def lengths(name: str, steps: np.ndarray, exploit: np.ndarray) -> None:
    learning = ~exploit[0]
    per_run = steps[:, learning].mean(axis=1)
    blocks = steps[:, learning].reshape(len(steps), -1, 500).mean(axis=(0, 2)) if learning.sum() % 500 == 0 else []
    greedy = [float(steps[r][exploit[r]].mean()) for r in range(len(steps))] if exploit.any() else []
    print(f"{name}: mean episode length over the learning trials, per run {np.round(per_run, 1).tolist()} "
          f"(mean {per_run.mean():.1f}); per 500 {np.round(blocks, 1).tolist()}; exploit, per run "
          f"{np.round(greedy, 1).tolist()} (mean {np.mean(greedy) if greedy else float('nan'):.1f})")  # fmt: skip


def random_play(env_id: str, episodes: int = 10_000, seed: int = 0) -> None:
    import gymnasium as gym

    env = gym.make(env_id)
    env.action_space.seed(seed)
    env.reset(seed=seed)
    lengths = []
    for _ in range(episodes):
        n, done = 0, False
        while not done:
            _, _, terminated, truncated, _ = env.step(env.action_space.sample())
            n, done = n + 1, terminated or truncated
        lengths.append(n)
        env.reset()
    print(f"random play on {env_id}: mean episode length {np.mean(lengths):.1f} over {episodes:,} episodes")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("pairs", nargs="*", metavar="NAME=FILE.h5")
    for pair in ap.parse_args().pairs:
        name, _, path = pair.partition("=")
        if name == "random":
            random_play(path)
        else:
            report(name, path)
            run_time(name, path)
