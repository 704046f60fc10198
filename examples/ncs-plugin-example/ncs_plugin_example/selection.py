"""Two operators on whole arrays: epsilon-greedy action selection and tournament parent selection."""

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from ncs_des.plugins import Plugin, action_fitness, hookimpl


class EpsilonGreedyParams(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    epsilon: float = Field(0.1, ge=0, le=1, description="chance of a uniformly random advocated action while learning")


class EpsilonGreedy(Plugin):
    """Action selection ``epsilon_greedy``: while learning, with probability
    ``epsilon`` an action advocated in [M] chosen uniformly, otherwise (and
    always in the exploit phase) the action with the largest summed fitness
    in [M]; a random action when [M] is empty."""

    name = "epsilon_greedy"
    Params = EpsilonGreedyParams

    @hookimpl
    def ncs_select_action(self, learner, ctx):
        if len(ctx.match) == 0:
            return int(learner.rng.integers(learner.n_actions))
        if ctx.explore and learner.rng.random() < self.params.epsilon:
            advocated = np.unique(ctx.match_actions)
            return int(advocated[learner.rng.integers(len(advocated))])
        return int(action_fitness(learner, ctx).argmax())


class TournamentParams(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    size: int = Field(2, ge=1, description="rules drawn (with replacement) per tournament; the fittest is a parent")


class TournamentParents(Plugin):
    """Parent selection ``tournament``: each parent is the fittest of ``size``
    rules drawn uniformly from the rule-base (ties: the first drawn)."""

    name = "tournament"
    Params = TournamentParams

    @hookimpl
    def ncs_select_parents(self, learner, n):
        rows = learner.rng.integers(0, learner.pop.size, (n, self.params.size))
        best = learner.pop.fitness[rows].argmax(axis=1)
        return rows[np.arange(n), best]
