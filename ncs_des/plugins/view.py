"""What a plugin sees of the learner: :class:`LearnerView`.

Plugins are typed against this small Protocol, not the concrete
:class:`ncs_des.learner.Learner` (the learner is the layer above plugins: a
plugin never imports it).  It names what a hook may read -- the rule-base, the
run's generator, the scenario's ``[learner]`` table, the number of actions,
[A]-1 -- and the learner's few write paths (``replace``, ``adjust``,
``new_rules``), and ``stages``, the one way a plugin calls another stage (the
GA's parent selection, mutation and constructivism:
``learner.stages.select_parents(learner=learner, n=2)``).

The scenario's ``[learner]`` table and the scenario itself are models of the
config layer, above plugins too: they are :data:`LearnerParams` and
:data:`ScenarioView` here (``Any``: read by attribute, as the built-ins do).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    import numpy as np

    from ..rulebase import Population, RuleBatch
    from .calling import Stages

#: the scenario's ``[learner]`` table (``ncs_des.config.scenario.LearnerConfig``)
LearnerParams = Any
#: a validated scenario (``ncs_des.config.scenario.Scenario``)
ScenarioView = Any


class LearnerView(Protocol):
    """The learner as a plugin sees it (:class:`ncs_des.learner.Learner` is one).

    Read only, except through the methods: ``pop`` (its trait rows,
    ``pop.fitness`` and ``pop.trait(name)``, a plugin may write), ``rng`` (the
    run's generator: draw only from it), ``params``, ``n_inputs``,
    ``n_actions``, ``n_outputs``, ``prev_action_set``, ``step_count``."""

    @property
    def pop(self) -> Population: ...
    @property
    def rng(self) -> np.random.Generator: ...
    @property
    def params(self) -> LearnerParams: ...
    @property
    def n_inputs(self) -> int: ...
    @property
    def n_actions(self) -> int: ...
    @property
    def n_outputs(self) -> int: ...
    @property
    def prev_action_set(self) -> np.ndarray: ...
    @property
    def step_count(self) -> int: ...
    @property
    def stages(self) -> Stages: ...

    def new_rules(self, n: int) -> RuleBatch: ...
    def replace(self, batch: RuleBatch, operator: str = "unnamed") -> np.ndarray: ...
    def adjust(self, rows: np.ndarray, changes: dict[str, np.ndarray]) -> None: ...
    def advocacy(self, rows: np.ndarray | None, inputs: np.ndarray) -> np.ndarray: ...
    def advocacy_of(self, genes: dict[str, np.ndarray], hidden: np.ndarray, inputs: np.ndarray) -> np.ndarray: ...
    def outputs(self, rows: np.ndarray, inputs: np.ndarray) -> np.ndarray: ...
