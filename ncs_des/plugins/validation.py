"""Checks of a scenario's combination of plugins, made at validation
(``ncs-des validate``, and before a run or a sweep writes anything): each
selected plugin's ``ncs_validate`` hook, given the scenario, a world built
from it and the rules' layout (output nodes and genome) its stages declare.

A plugin's refusal, or an exception it raises, is one :class:`~ncs_des.errors.NcsError`
line naming the plugin and its package; the caller names the scenario file.
"""

from __future__ import annotations

from ..errors import NcsError, one_line
from .calling import Hooks, Stages
from .manager import build_manager
from .registry import select


def check_combination(scenario, world) -> None:
    """Call ``ncs_validate`` of every selected plugin (stages first, then the
    observers); raise :class:`NcsError` with the first refusal."""
    selection = select(scenario)
    hooks = Hooks(build_manager(selection))
    stages = Stages(hooks)
    n_outputs = stages.n_outputs(params=scenario.learner, n_actions=world.n_actions)
    genes = stages.gene_specs(params=scenario.learner, n_inputs=world.n_inputs, n_outputs=n_outputs)
    labels = {c.spec.name: c.spec.label for c in selection.unique()}
    order = list(labels)
    calls = sorted(hooks.each("ncs_validate"), key=lambda c: order.index(c.name) if c.name in order else len(order))
    for call in calls:
        label = labels.get(call.name, f"plugin {call.name!r}")
        try:
            problem = call(scenario=scenario, world=world, n_outputs=n_outputs, genes=genes)
        except Exception as exc:  # noqa: BLE001 - a plugin's check is third-party code: blame it
            raise NcsError(f"{label}: ncs_validate failed: {one_line(exc)}") from None
        if problem is not None:
            text = " ".join(str(problem).split())
            raise NcsError(f"{label}: {text}")
