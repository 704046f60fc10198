"""NCS as a plain agent for a Gymnasium loop the user drives.

::

    env = gymnasium.make("FrozenLake-v1", is_slippery=False)
    agent = NCSAgent("scenarios/frozenlake.toml", env.observation_space, env.action_space)
    obs, _ = env.reset(seed=0)
    while ...:
        obs, reward, terminated, truncated, _ = env.step(agent.act(obs))
        agent.learn(reward, terminated, truncated, obs)
        if terminated or truncated:
            obs, _ = env.reset()

The scenario gives the learner: its ``[learner]`` table, its plugins and
their ``[params.NAME]``, and ``run.seed``.  Its ``[world]`` is not run; if it
is a ``kind = "gymnasium"`` world, its ``reward_scale`` and ``box_range`` are
the defaults of the same arguments here.  Observations are encoded as that
world encodes them (:class:`~ncs_des.worlds.gymenv.Encoder`).  One ``act``
is one decision; ``learn`` reinforces it (and runs the GA, in the learning
phase) and, when the episode ends, closes the trial.  ``explore = False`` is
the exploit phase: no GA, deterministic selection.  Actions last one tick, so
T-NCS's continuation does not apply.  A first ``env.reset(seed=env_seed(run.seed,
r))`` makes the loop run ``r`` of ``ncs-des run`` on that scenario, bit for bit.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .config.loading import Loaded, load
from .errors import NcsError
from .kernel.outcomes import StepContext, step_outcome
from .kernel.trial import Trial
from .learner.learner import Learner
from .plugins.context import RunContext
from .plugins.manager import build_manager
from .plugins.registry import select
from .runs.build import run_streams
from .worlds.gymenv import Encoder, GymConfig, first_reset_seed


def env_seed(scenario_seed: int, run_index: int = 0) -> int:
    """The seed a ``gymnasium`` world gives its environment's first reset in run ``run_index`` of a
    scenario with ``run.seed = scenario_seed``.  A plain loop that seeds its first ``env.reset`` with it
    (and resets unseeded after) gives the agent of that run the kernel's trials, bit for bit."""
    _, world_seq = run_streams(scenario_seed, run_index)
    return first_reset_seed(np.random.default_rng(world_seq))


class AgentError(NcsError, RuntimeError):
    """:class:`NCSAgent` called out of turn: ``act`` and ``learn`` alternate, one ``learn`` per ``act``."""


class _Spaces:
    """What a plugin's ``ncs_run_start`` may read of the world: its size, and one tick a second."""

    tick_seconds = 1.0

    def __init__(self, n_inputs: int, n_actions: int):
        self.n_inputs, self.n_actions = n_inputs, n_actions


class NCSAgent:
    """The learner of a scenario, driven one decision at a time.

    ``scenario``: a scenario file's path, or a :class:`~ncs_des.config.loading.Loaded`;
    ``observation_space`` and ``action_space``: Gymnasium spaces (a ``Discrete``
    action space; observations as the ``gymnasium`` world takes them);
    ``run_index``: which replicate's seed to use.  Public state: ``learner``,
    ``explore``, ``trial`` (episodes closed so far) and ``steps`` (of this episode)."""

    def __init__(self, scenario, observation_space, action_space, *, reward_scale: float | None = None,
                 box_range=None, run_index: int = 0, explore: bool = True):  # fmt: skip
        loaded = scenario if isinstance(scenario, Loaded) else load(Path(scenario))
        cfg = loaded.config
        world = cfg.world if isinstance(cfg.world, GymConfig) else None
        self.reward_scale = float(reward_scale if reward_scale is not None else (world.reward_scale if world else 1.0))
        box_range = box_range if box_range is not None else (world.box_range if world else None)
        self.encode = Encoder(observation_space, box_range)
        if not hasattr(action_space, "n"):
            raise ValueError(f"action_space: expected a Discrete space, got {action_space}")
        self._start = int(getattr(action_space, "start", 0))
        learner_seq, _ = run_streams(cfg.run.seed, run_index)
        pm = build_manager(select(cfg))
        self.learner = Learner(cfg.learner, self.encode.width, int(action_space.n), pm,
                               np.random.default_rng(learner_seq),
                               self.encode.distinct)  # fmt: skip
        self.learner.hooks.notify("ncs_run_start", learner=self.learner,
                                  world=_Spaces(self.encode.width, int(action_space.n)), run_index=run_index,
                                  context=RunContext(run_index))
        self.explore = explore
        self.trial = 0
        self._taken: Trial | None = None  # the trial in progress, made at its first act
        self._ctx: StepContext | None = None

    @property
    def steps(self) -> int:
        """Decisions reinforced so far in this episode."""
        return 0 if self._taken is None else self._taken.stats.steps

    def act(self, obs) -> int:
        """Decide on ``obs``: the action to take (in the action space's own numbering).  A second
        ``act`` before the first decision's ``learn`` is an :class:`AgentError` (nothing changes):
        the learner would lose the decision it owes a reward."""
        if self._ctx is not None:
            raise AgentError(
                "NCSAgent.act: the last decision has not been reinforced; call learn(reward, terminated, truncated) "
                "after each act()"
            )
        if self._taken is None:
            self._taken = Trial(self.learner, self.trial, self.explore, 0)
        self._taken.explore = self.explore  # public state: a change takes effect at the next decision
        self._ctx = self._taken.decide(self.encode(obs))
        return self._ctx.action + self._start

    def learn(self, reward: float, terminated: bool, truncated: bool, next_obs=None) -> None:
        """Reinforce the last decision with the step's ``reward`` (times ``reward_scale``); an episode
        that ``terminated`` or was ``truncated`` closes the trial.  ``next_obs`` is not needed (the
        next ``act`` brings it) and is accepted for the usual loop's shape."""
        if self._ctx is None or self._taken is None:
            raise AgentError("NCSAgent.learn: no decision to reinforce; call act(obs) first")
        if self._taken.learn(self._ctx,
                             step_outcome(float(reward) * self.reward_scale, bool(terminated), bool(truncated))):
            self._taken.end(self._ctx)
            self.trial += 1
            self._taken = None
        self._ctx = None
