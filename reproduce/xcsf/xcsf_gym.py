"""NCS and XCSF (the PyPI package ``xcsf``) on the same Gymnasium environment, in the same minutes.

Usage: .venv/bin/python reproduce/xcsf/xcsf_gym.py SCENARIO [--runs N] [--check HISTORY.h5] [--set KEY=VALUE]
           [--xcsf-trials T] [--xcsf-replay] [--only-xcsf]                        (needs ``pip install xcsf``)

SCENARIO is a ``kind = "gymnasium"`` scenario (``scenarios/frozenlake.toml``, ``frozenlake8x8.toml``,
``cartpole.toml``).  For each run index r (default: the scenario's ``run.runs``), one plain Gymnasium loop
drives, in turn:

* NCS: ``ncs_des.agent.NCSAgent`` with the scenario's learner and run r's seed, on an environment seeded as
  the ``gymnasium`` world seeds run r's, so its trials are run r of ``ncs-des run SCENARIO`` bit for bit
  (``--check`` compares them with such a history and stops on a difference);
* XCSF on the same environment, seeded the same way: Gymnasium observations encoded as the world encodes
  them (``Encoder``), the scenario's population size, ``gamma`` and reward scale, the XCS settings and
  neural conditions of ``reproduce/xcsf/xcsf_woods1.py`` (``make_xcs``; ``e0`` 1% of ``reward_scale``), and
  its documented reinforcement API (``init_trial``, ``decision``, ``update``, ``end_trial``): explore
  with probability 0.5 in the learning trials, greedy in the exploit ones.  ``update``'s ``done`` is
  Gymnasium's ``terminated`` (a truncated episode is not a terminal state).  ``--xcsf-replay`` drives
  XCSF as its own CartPole example does instead (experience replay of supervised fits; ``xcsf_replay``).

Both run ``run.trials`` episodes (XCSF ``--xcsf-trials``, if given), the last ``run.exploit_trials`` in
the exploit phase.  Prints per run
and learner: the mean episode length over the learning trials, the share of exploit trials with a reward
> 0 (the goal, on FrozenLake) and their mean steps, and environment steps per second of wall time (the
environment's own time included, the same for both).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from xcsf_woods1 import make_xcs

from ncs_des import analysis as an
from ncs_des.agent import NCSAgent, env_seed
from ncs_des.config.loading import load
from ncs_des.worlds.gymenv import Encoder, GymConfig, make_env


def episodes(env, seed: int, trials: int, exploit: int, act, learn, stepped=None, ended=None):
    """Run ``trials`` episodes (``act(obs, explore)``, ``learn(reward, terminated, truncated)``; then
    ``stepped(next_obs, action)`` after each step and ``ended()`` after each learning episode, if given):
    their steps and summed env rewards, and the wall seconds."""
    steps, rewards = np.zeros(trials, dtype=np.int64), np.zeros(trials)
    start = time.perf_counter()
    obs, _ = env.reset(seed=seed)
    for t in range(trials):
        explore = t < trials - exploit
        while True:
            action = act(obs, explore)
            obs, reward, terminated, truncated, _ = env.step(action)
            learn(reward, terminated, truncated)
            if stepped is not None:
                stepped(obs, action)
            steps[t] += 1
            rewards[t] += reward
            if terminated or truncated:
                break
        if ended is not None and explore:
            ended()
        obs, _ = env.reset()
    return steps, rewards, time.perf_counter() - start


def ncs(loaded, cfg: GymConfig, run: int):
    env = make_env(cfg)
    agent = NCSAgent(loaded, env.observation_space, env.action_space, run_index=run)

    def act(obs, explore):
        agent.explore = explore
        return agent.act(obs)

    return episodes(env, env_seed(loaded.config.run.seed, run), loaded.config.run.trials,
                    loaded.config.run.exploit_trials, act, agent.learn)  # fmt: skip


def xcsf(loaded, cfg: GymConfig, run: int, trials: int | None = None):
    env = make_env(cfg)
    encode = Encoder(env.observation_space, cfg.box_range)
    lc = loaded.config.learner
    xcs = make_xcs(encode.width, int(env.action_space.n), lc.population, lc.gamma, 0.01 * cfg.reward_scale,
                   seed=loaded.config.run.seed + run, max_steps=10**9)  # fmt: skip
    first = int(env.action_space.start)
    state = {"started": False}

    def act(obs, explore):
        if not state["started"]:
            xcs.init_trial()
            state["started"] = True
        xcs.init_step()
        return xcs.decision(encode(obs).astype(np.float64), explore) + first

    def learn(reward, terminated, truncated):
        xcs.update(float(reward) * cfg.reward_scale, bool(terminated))
        xcs.end_step()
        if terminated or truncated:
            xcs.end_trial()
            state["started"] = False

    return episodes(env, env_seed(loaded.config.run.seed, run), trials or loaded.config.run.trials,
                    loaded.config.run.exploit_trials, act, learn)  # fmt: skip


def xcsf_replay(loaded, cfg: GymConfig, run: int, trials: int | None = None):
    """XCSF as its own CartPole example drives it (python/example_cartpole.py of xcsf-dev/xcsf, 1.5): a
    supervised XCSF of one prediction per action (neural conditions that grow, quadratic RLS
    predictions) fitted by Q-learning targets (``gamma`` the scenario's) from a replay memory of 50,000
    steps, 5,000 replayed after each episode; epsilon-greedy, epsilon 1 decaying by 0.98 per episode to
    0.1, 0 in the exploit trials.  The example's settings, but the scenario's population size and the
    raw observations it uses."""
    import random
    from collections import deque

    import xcsf as xcsf_package

    env = make_env(cfg)
    n_actions = int(env.action_space.n)
    seed = loaded.config.run.seed + run
    rng = random.Random(seed)
    grow = {"type": "connected", "activation": "selu", "evolve_weights": True, "evolve_neurons": True,
            "n_init": 1, "n_max": 100, "max_neuron_grow": 1}  # fmt: skip
    out = {"type": "connected", "activation": "linear", "evolve_weights": True, "n_init": 1}
    xcs = xcsf_package.XCS(
        x_dim=int(np.prod(env.observation_space.shape)), y_dim=n_actions, n_actions=1, omp_num_threads=1,
        random_state=seed, pop_init=False, max_trials=1, pop_size=loaded.config.learner.population, theta_del=100,
        e0=0.001, alpha=1, beta=0.05, ea={"select_type": "roulette", "theta_ea": 100, "lambda": 2},
        condition={"type": "neural", "args": {"layer_0": grow, "layer_1": out}}, prediction={"type": "rls_quadratic"},
    )  # fmt: skip
    gamma, scale = loaded.config.learner.gamma, cfg.reward_scale
    memory: deque = deque(maxlen=50_000)
    state = {"epsilon": 1.0, "last": None}

    def predict(obs):
        return xcs.predict(np.asarray(obs, dtype=np.float64).reshape(1, -1))[0]

    def act(obs, explore):
        state["last"] = np.asarray(obs, dtype=np.float64)
        if explore and rng.random() < state["epsilon"]:
            return rng.randrange(n_actions)
        q = predict(obs)
        return int(rng.choice(np.flatnonzero(q == q.max())))

    def learn(reward, terminated, truncated):
        state["pending"] = (state["last"], reward * scale, terminated or truncated)

    def remember(next_obs, action):
        obs, reward, done = state.pop("pending")
        memory.append((obs, action, reward, np.asarray(next_obs, dtype=np.float64), done))

    def replay():
        for obs, action, reward, next_obs, done in rng.sample(list(memory), min(len(memory), 5_000)):
            target = predict(obs)
            target[action] = reward if done else reward + gamma * predict(next_obs).max()
            xcs.fit(obs.reshape(1, -1), target.reshape(1, -1), warm_start=True, verbose=False)
        state["epsilon"] = max(0.1, state["epsilon"] * 0.98)

    return episodes(env, env_seed(loaded.config.run.seed, run), trials or loaded.config.run.trials,
                    loaded.config.run.exploit_trials, act, learn, remember, replay)  # fmt: skip


def describe(steps, rewards, wall, exploit: int) -> str:
    learning, ex = steps[: len(steps) - exploit], slice(len(steps) - exploit, None)
    line = (f"learning episodes {learning.mean():.1f} steps "
            f"(last 10% {learning[-max(1, len(learning) // 10):].mean():.1f})")
    if exploit:
        ok = rewards[ex] > 0
        line += (f", exploit: reward > 0 in {ok.mean():.3f}, {steps[ex].mean():.2f} steps "
                 f"({steps[ex][ok].mean() if ok.any() else float('nan'):.2f} of those)")  # fmt: skip
    return line + f"; {steps.sum():,} steps, {steps.sum() / wall:,.0f} steps/s"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", type=Path)
    ap.add_argument("--runs", type=int, help="run indices 0..N-1 (default: the scenario's run.runs)")
    ap.add_argument("--first", type=int, default=0,
                    help="start at run index FIRST (to split the runs between machines)")
    ap.add_argument("--xcsf-trials", type=int,
                    help="XCSF's episodes, the last run.exploit_trials greedy (default: run.trials)")
    ap.add_argument("--xcsf-replay", action="store_true",
                    help="XCSF as its CartPole example drives it (experience replay), "
                         "not its reinforcement API")  # fmt: skip
    ap.add_argument("--only-xcsf", action="store_true", help="run XCSF alone (no NCS, so no speed comparison)")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="override a scenario key, as ncs-des run --set")  # fmt: skip
    ap.add_argument("--check", type=Path, help="a history of the scenario: NCS's trials must equal its runs'")
    args = ap.parse_args()
    loaded = load(args.scenario, args.overrides)
    cfg = loaded.config.world
    if not isinstance(cfg, GymConfig):
        raise SystemExit(f"{args.scenario}: world.kind: expected 'gymnasium'")
    exploit = loaded.config.run.exploit_trials
    totals = {"ncs": [0, 0.0], "xcsf": [0, 0.0]}
    for run in range(args.first, args.runs or loaded.config.run.runs):
        for name in ("xcsf",) if args.only_xcsf else ("ncs", "xcsf"):
            if name == "ncs":
                steps, rewards, wall = ncs(loaded, cfg, run)
            else:
                steps, rewards, wall = (xcsf_replay if args.xcsf_replay else xcsf)(loaded, cfg, run, args.xcsf_trials)
            totals[name][0] += int(steps.sum())
            totals[name][1] += wall
            print(f"run {run} {name}: {describe(steps, rewards, wall, exploit)}", flush=True)
            if name == "ncs" and args.check is not None:
                kept = an.trials(args.check, "steps")[run]
                if not np.array_equal(kept, steps):
                    raise SystemExit(f"{args.check}: run {run}'s steps differ from the agent loop's")
                print(f"run {run} ncs: the same steps per trial as {args.check.name}'s run {run}")
    for name, (n, wall) in totals.items():
        if n:
            print(f"{name} overall: {n:,} steps in {wall:.0f} s, {n / wall:,.0f} steps/s")


if __name__ == "__main__":
    main()
