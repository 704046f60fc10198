"""The call of each stage hook, as a type: one Protocol per stage hook.

Each Protocol's ``__call__`` is its hook's specification in
:mod:`.hookspecs`, argument for argument and type for type, keyword only (a
hook is called by keyword): :class:`~.calling.Stages` holds one callable of
each, so mypy checks every call of a stage against the contract.
``tests/test_hook_contract.py`` holds each Protocol to its hookspec.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    import numpy as np

    from ..kernel.outcomes import StepContext
    from ..rulebase import GeneSpec, RuleBatch
    from .view import LearnerParams, LearnerView


class GeneSpecs(Protocol):
    def __call__(self, *, params: LearnerParams, n_inputs: int, n_outputs: int) -> dict[str, GeneSpec]: ...


class Forward(Protocol):
    def __call__(self, *, learner: LearnerView, genes: dict[str, np.ndarray], hidden: np.ndarray,
                 inputs: np.ndarray) -> np.ndarray: ...


class Match(Protocol):
    def __call__(self, *, learner: LearnerView, outputs: np.ndarray) -> np.ndarray: ...


class NOutputs(Protocol):
    def __call__(self, *, params: LearnerParams, n_actions: int) -> int: ...


class Cover(Protocol):
    def __call__(self, *, learner: LearnerView, ctx: StepContext) -> np.ndarray | None: ...


class SelectAction(Protocol):
    def __call__(self, *, learner: LearnerView, ctx: StepContext) -> int: ...


class Continue(Protocol):
    def __call__(self, *, learner: LearnerView, ctx: StepContext, x: np.ndarray) -> bool: ...


class Reinforce(Protocol):
    def __call__(self, *, learner: LearnerView, ctx: StepContext) -> np.ndarray | None: ...


class Discover(Protocol):
    def __call__(self, *, learner: LearnerView, ctx: StepContext) -> int | None: ...


class SelectParents(Protocol):
    def __call__(self, *, learner: LearnerView, n: int) -> np.ndarray: ...


class Mutate(Protocol):
    def __call__(self, *, learner: LearnerView, batch: RuleBatch) -> None: ...


class Construct(Protocol):
    def __call__(self, *, learner: LearnerView, batch: RuleBatch) -> None: ...


class SelectDeletion(Protocol):
    def __call__(self, *, learner: LearnerView, n: int, incoming: RuleBatch | None) -> np.ndarray: ...


#: ``{stage hook: its Protocol}``, in the order of the hookspecs
SIGNATURE: dict[str, type] = {
    "ncs_gene_specs": GeneSpecs,
    "ncs_forward": Forward,
    "ncs_match": Match,
    "ncs_n_outputs": NOutputs,
    "ncs_cover": Cover,
    "ncs_select_action": SelectAction,
    "ncs_continue": Continue,
    "ncs_reinforce": Reinforce,
    "ncs_discover": Discover,
    "ncs_select_parents": SelectParents,
    "ncs_mutate": Mutate,
    "ncs_construct": Construct,
    "ncs_select_deletion": SelectDeletion,
}
