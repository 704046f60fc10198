"""Continuous-valued actions (the paper's section 10: "since NCS uses neural
networks to generalize at the level of state-action pairs it can be used with
continuous value actions without alteration"): action selection
``roulette_controls``.

A world with ``controls`` (the arena with ``turn = "controlled"``: one, the
sharpness of a turn) takes that many real values with each action.  The
rules then carry as many more outputs after their actions' (matching ignores
them: ``params.any_positive.controls``), and this stage sets them:

* the action is chosen as ``roulette`` chooses it (the summed fitness of its
  advocates in [M]);
* each control is ``offset`` plus the fitness-weighted mean, over [A] (the
  members of [M] advocating that action), of the rules' outputs for it at
  the decision's input, clipped to [0, 1] (the plain mean if their fitness
  sums to 0).  The default offset 0.25 is the arena's fixed turn, so a rule
  whose control output is 0 turns as the paper's robot does (with offset 0,
  half the seeded rules would not turn at all: measured, reproduce/beyond/NOTES.md).

The value holds while the action runs (the continuation stage may shrink [A]
or change the action at a sensor sample; the control stays as decided).  So
credit for a good turn rate goes where the bucket brigade sends it, to the
rules of [A], and the GA evolves the control outputs with the rest of each
network.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from ...errors import NcsError
from ...strict import Strict
from ..hookspecs import hookimpl
from .selection import RouletteActionSelection, match_fitness


class ControlParams(Strict):
    offset: float = Field(0.25,
                          description="a control is this plus [A]'s fitness-weighted mean output "
                                      "for it, clipped to [0, 1] "
                                            "(0.25: the arena's fixed turn)")  # fmt: skip


def controls_of(learner, rows, x, fitness, offset: float = 0.0) -> tuple[float, ...]:
    """``offset`` plus the fitness-weighted mean of the control outputs of
    ``rows`` at input ``x``, each clipped to [0, 1]."""
    if not len(rows):  # no rule advocates it (an empty [M]): the offset alone
        return (float(np.clip(offset, 0.0, 1.0)),) * (learner.n_outputs - learner.n_actions)
    out = learner.outputs(rows, np.asarray(x, dtype=np.float64)[None, :])[0][:, learner.n_actions :]  # (k, n)
    total = fitness.sum()
    mean = fitness @ out / total if total > 0 else out.mean(axis=0)
    return tuple(np.clip(offset + mean, 0.0, 1.0).tolist())


class RouletteControls(RouletteActionSelection[ControlParams]):
    """Action selection ``roulette_controls``: ``roulette``, and the action's real-valued controls from [A]."""

    name = "roulette_controls"
    Params = ControlParams

    @staticmethod
    def problem(world, n_outputs: int) -> str | None:
        """Why the world's controls and the rules' control outputs do not agree (or None)."""
        wanted, extra = getattr(world, "controls", 0), n_outputs - world.n_actions
        if not wanted or extra != wanted:
            return (f"learner.plugins.select_action = \"roulette_controls\": the world takes {wanted} controls "
                    f"(world.turn = \"controlled\": 1) and the rules have {extra} control outputs "
                    f"(params.any_positive.controls); expected the same number, at least 1")  # fmt: skip
        return None

    @hookimpl
    def ncs_validate(self, world, n_outputs):
        return self.problem(world, n_outputs)

    @hookimpl
    def ncs_run_start(self, learner, world, run_index):
        """The same check, for callers that build a run without validating it (``NCSAgent``, ``execute``)."""
        problem = self.problem(world, learner.n_outputs)
        if problem is not None:
            raise NcsError(problem)

    @hookimpl
    def ncs_select_action(self, learner, ctx):
        action = super().ncs_select_action(learner, ctx)
        in_set = ctx.match_actions == action
        ctx.controls = controls_of(learner, ctx.match[in_set], ctx.x, match_fitness(learner, ctx)[in_set],
                                   self.params.offset)
        return action
