"""Hook specifications: the contract of every learner stage and observer.

Every stage of the learner is a hook, and the built-in NCS is nothing but a set
of ordinary plugins implementing them (:mod:`ncs_des.plugins.builtin`).  A
scenario names, for each stage, which plugin serves it (``[learner.plugins]``,
the stages are :data:`ncs_des.plugins.stages.STAGES`); only the chosen plugins
are registered for a run, so a stage hook has exactly one implementation
(plus any wrappers) and is ``firstresult``.  Observer hooks are called on every
registered plugin that implements them.  Each hook's category (stage,
observer, state, traits, validation) is written once, by the decorator that
declares it (:func:`stage_hook`, :data:`observer_hook`...); :data:`CATEGORY`,
:data:`STAGE_OF` and every list of hooks elsewhere are derived from it, and
:class:`ncs_des.plugins.calling.Hooks` calls each category its own way.

Stage hooks are called **once per step on whole arrays**, never once per rule:
the rule-base is a struct of arrays (:class:`ncs_des.learner.Population`) and
an implementation works on it with numpy.  docs/plugins.md gives the order in
which they are called, and what each may read and write.

Arguments are passed by keyword; an implementation may accept any subset of
the arguments named here (pluggy's rule), and an argument name that is not
here is an error found before a run starts.  The names a hook reads are
stable: ``learner.pop``, ``learner.rng``, ``learner.params`` (the scenario's
``[learner]`` table), ``learner.n_actions``, ``learner.prev_action_set`` (read
only), and on the context ``ctx.x``, ``ctx.match``, ``ctx.match_actions``,
``ctx.action``, ``ctx.action_set``, ``ctx.outcome`` and ``ctx.explore``
(and ``ctx.controls``, which an action-selection stage sets for a world with
real-valued ``controls``).  A plugin changes rules only through the learner (``learner.replace`` for new
rules, ``learner.adjust`` for a step on the genes of rules in place) and the
rule-base's trait rows (``learner.pop.fitness``, ``learner.pop.trait(name)``).
A plugin's own parameters are on the plugin (``self.params``), not on the learner.

The ``learner`` argument is typed :class:`~ncs_des.plugins.view.LearnerView`
(what a plugin may read and call), not the concrete learner; a plugin calls
another stage through ``learner.stages`` (:class:`~ncs_des.plugins.calling.Stages`,
each stage's call typed as its specification here, :mod:`.signatures`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import pluggy

if TYPE_CHECKING:
    import numpy as np

    from ..kernel.changes import ChangeBase
    from ..kernel.outcomes import StepContext
    from ..kernel.world import World
    from ..rulebase import GeneSpec, RuleBatch
    from .context import RunContext
    from .view import LearnerParams, LearnerView, ScenarioView

PROJECT = "ncs_des"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)

# --------------------------------------------------------------------------
# Categories: written once, on each hookspec, by the decorator that declares it.
# --------------------------------------------------------------------------
#: a stage: one implementation (the plugin the scenario chose for the stage),
#: ``firstresult``, its answer used
STAGE = "stage"
#: called on every registered plugin that implements it, last registered
#: first; answers ignored
OBSERVER = "observer"
#: a plugin's per-run state across a checkpoint: called plugin by plugin,
#: each answer kept apart
STATE = "state"
#: the per-rule values a plugin declares, plugin by plugin, when the learner is built
TRAITS = "traits"
#: a plugin's check of the scenario, plugin by plugin, at validation
VALIDATION = "validation"
CATEGORIES: tuple[str, ...] = (STAGE, OBSERVER, STATE, TRAITS, VALIDATION)


def _declare(category: str, stage: str | None = None):
    """A hookspec decorator recording ``category`` (and a stage hook's
    ``stage``, a name of :data:`ncs_des.plugins.stages.STAGES`) on the
    function as ``ncs_category`` / ``ncs_stage``; a stage hook is
    ``firstresult``, no other hook is."""

    def declare(function):
        function.ncs_category = category
        function.ncs_stage = stage
        return hookspec(firstresult=category == STAGE)(function)

    return declare


def stage_hook(stage: str):
    """Declare a hook of stage ``stage`` (category :data:`STAGE`)."""
    return _declare(STAGE, stage)


observer_hook = _declare(OBSERVER)
state_hook = _declare(STATE)
traits_hook = _declare(TRAITS)
validation_hook = _declare(VALIDATION)


# --------------------------------------------------------------------------
# Stage: representation (what a rule is and how it processes an input)
# --------------------------------------------------------------------------
@traits_hook
def ncs_rule_traits(params: LearnerParams) -> dict[str, float]:
    """Declare per-rule real values this plugin keeps (a prediction, an error,
    a time stamp...) beside fitness, mu, psi and omega.  Any selected plugin
    may implement it; called once, when the learner is built.

    The rule-base stores each declared trait as one more row of its
    ``traits`` array, so it is copied to offspring (``pop.take``: a child
    starts with its parent's value), written with each rule, kept in
    snapshots (``snapshots/traits/<name>``) and checkpoints, like mu.  Read
    and write it as a whole array: ``learner.pop.trait(name)``, and on a
    batch of new rules ``batch.trait(name)``.  A name is declared by one
    plugin only (the one that changes it), is an identifier, and is none of
    fitness, mu, psi, omega, hidden, ids, parents, birth.

    :param params: the scenario's ``[learner]`` table.
    :return: ``{name: value}``: each trait and the value a fresh rule (the
        initial rule-base, covering) starts with.  Used.
    """


@stage_hook("representation")
def ncs_gene_specs(params: LearnerParams, n_inputs: int, n_outputs: int) -> dict[str, GeneSpec]:
    """Declare the genome of a rule.

    Seeding, masking of disconnected nodes, mutation and constructivism all
    work from this, whatever the representation.  Called once, when the
    learner is built.

    :param params: the scenario's ``[learner]`` table (``hidden_max`` sizes
        the hidden layer).
    :param n_inputs: the world's input width.
    :param n_outputs: output nodes per rule, as the matching stage asks.
    :return: ``{gene_name: GeneSpec}``: each gene array's shape (without the
        rule axis), which axis is indexed by hidden node (``None`` if none;
        entries past ``hidden_max`` on that axis, such as an output bias, are
        always connected), its uniform seeding range and its bounds after
        mutation.  Used.
    """


@stage_hook("representation")
def ncs_forward(learner: LearnerView, genes: dict[str, np.ndarray], hidden: np.ndarray,
                inputs: np.ndarray) -> np.ndarray:
    """Compute the output activations of some rules for some inputs.

    Called on match-cache misses and for replaced rows, never per rule.

    :param learner: the learner.
    :param genes: gene arrays with a leading rule axis (read only).
    :param hidden: the rules' connected hidden counts; nodes at index >= count
        contribute nothing.
    :param inputs: ``(n_inputs, input_width)``.
    :return: activations, shape ``(n_inputs, n_rules, n_outputs)``.  Used.
    """


# --------------------------------------------------------------------------
# Stage: matching
# --------------------------------------------------------------------------
@stage_hook("match")
def ncs_match(learner: LearnerView, outputs: np.ndarray) -> np.ndarray:
    """Turn output activations into advocated actions.

    A pure function of ``outputs``: its result is cached per distinct input.

    :param learner: the learner.
    :param outputs: activations ``(..., n_outputs)`` (read only).
    :return: an integer array of shape ``outputs.shape[:-1]``: the advocated
        action, ``-1`` where the rule does not match.  Used.
    """


@stage_hook("match")
def ncs_n_outputs(params: LearnerParams, n_actions: int) -> int:
    """Say how many output nodes a rule needs under this matching rule.

    :param params: the scenario's ``[learner]`` table.
    :param n_actions: the world's number of actions.
    :return: output nodes per rule (e.g. ``n_actions + 1`` for an extra "not
        for me" node).  Used.
    """


# --------------------------------------------------------------------------
# Stage: covering
# --------------------------------------------------------------------------
@stage_hook("cover")
def ncs_cover(learner: LearnerView, ctx: StepContext) -> np.ndarray | None:
    """Decide whether [M] needs covering and, if so, write new rule(s) that
    match ``ctx.x`` (through ``learner.replace``).

    :param learner: the learner.
    :param ctx: the decision, with [M] (``ctx.match``, ``ctx.match_actions``,
        ``ctx.match_fitness``) formed.
    :return: the rows written (an int array), or None / an empty array when
        none were.  Used: the learner rebuilds [M] when rows are returned.
    """


# --------------------------------------------------------------------------
# Stage: action selection
# --------------------------------------------------------------------------
@stage_hook("select_action")
def ncs_select_action(learner: LearnerView, ctx: StepContext) -> int:
    """Choose the action to perform from [M].

    :param learner: the learner.
    :param ctx: the decision, with [M] formed; ``ctx.explore`` is False in the
        exploit phase (deterministic selection expected).
    :return: the action, ``0 .. learner.n_actions - 1``.  Used: [A] is the
        members of [M] advocating it.
    """


# --------------------------------------------------------------------------
# Stage: continuation (worlds whose actions last; T-NCS, paper section 8.1)
# --------------------------------------------------------------------------
@stage_hook("continuation")
def ncs_continue(learner: LearnerView, ctx: StepContext, x: np.ndarray) -> bool:
    """Keep or drop the running action at a sensor sample.

    Only called in worlds whose actions last (the arena); a grid move is never
    sampled.  May change ``ctx.action_set`` (e.g. remove the rules that no
    longer match) and ``ctx.action`` (the action the remaining rules now
    advocate), and pay any tax on the rules it removes; reinforcement sees the
    final ``ctx.action_set`` when the action ends.

    :param learner: the learner.
    :param ctx: the decision whose action is running.
    :param x: the input sampled now.
    :return: True to continue, False to drop the action.  Used.
    """


# --------------------------------------------------------------------------
# Stage: reinforcement
# --------------------------------------------------------------------------
@stage_hook("reinforce")
def ncs_reinforce(learner: LearnerView, ctx: StepContext) -> np.ndarray | None:
    """Update fitness after the world answered ``ctx.outcome``.

    ``learner.prev_action_set`` is the previous action set [A]-1 (read only:
    the learner keeps it, drops the rules that are overwritten from it, and
    clears it when a trial ends).  ``ctx.outcome.duration`` is the action's
    length in world ticks and ``ctx.trial_time`` the trial's ticks at the
    decision; a plugin that needs seconds reads ``world.tick_seconds`` in
    ``ncs_run_start``.

    :param learner: the learner.
    :param ctx: the decision, with ``ctx.outcome`` set.
    :return: the rows to pay next time (the new [A]-1; an empty array or None
        for none).  Used.
    """


# --------------------------------------------------------------------------
# Stage: discovery (the genetic algorithm) and its sub-stages
# --------------------------------------------------------------------------
@stage_hook("discover")
def ncs_discover(learner: LearnerView, ctx: StepContext) -> int | None:
    """Decide whether to run the GA now and run it (through the parent
    selection, mutation, constructivism and deletion stages:
    ``learner.stages.select_parents``, ``learner.stages.mutate``,
    ``learner.stages.construct``, and ``learner.replace``, which calls the
    deletion stage).

    Called after reinforcement on every step of the learning phase
    (``ctx.outcome`` set) and once more when a learning trial ends, with
    ``ctx.trial_end`` True.  Never called in the exploit phase.

    :param learner: the learner.
    :param ctx: the decision just reinforced (or the trial's last one).
    :return: the number of GA invocations performed (None: 0).  Used: counted
        in the trial record's ``ga_events``.
    """


@stage_hook("select_parents")
def ncs_select_parents(learner: LearnerView, n: int) -> np.ndarray:
    """Choose GA parents over the whole rule-base.

    :param learner: the learner.
    :param n: how many.
    :return: ``n`` parent rows (an int array).  Used.
    """


@stage_hook("mutate")
def ncs_mutate(learner: LearnerView, batch: RuleBatch) -> None:
    """Mutate offspring in place, including any self-adaptive rates they carry.

    :param learner: the learner.
    :param batch: the offspring (copies of their parents), modified in place.
    :return: nothing; ignored.
    """


@stage_hook("constructivism")
def ncs_construct(learner: LearnerView, batch: RuleBatch) -> None:
    """Apply constructivism to offspring in place (connect or disconnect hidden nodes).

    :param learner: the learner.
    :param batch: the offspring, after mutation, modified in place.
    :return: nothing; ignored.
    """


@stage_hook("delete")
def ncs_select_deletion(learner: LearnerView, n: int, incoming: RuleBatch | None) -> np.ndarray:
    """Choose the rows new rules overwrite.

    :param learner: the learner.
    :param n: how many rows.
    :param incoming: ``None`` for ``n`` independent draws over the rule-base
        as it is, or the batch of the ``n`` rules about to be written: then
        the rules replace one after the other, so draw ``j`` must treat the
        rows drawn before it as already holding incoming rules ``0 .. j-1``
        (a later newcomer may overwrite an earlier one).
    :return: ``n`` rows (an int array).  Used.
    """


# --------------------------------------------------------------------------
# Validation: every selected plugin that implements it is called.
# --------------------------------------------------------------------------
@validation_hook
def ncs_validate(scenario: ScenarioView, world: World, n_outputs: int, genes: Mapping[str, GeneSpec]) -> str | None:
    """Say whether this plugin can run with the rest of the scenario: the
    world, the other stages' plugins, the parameters.  Called by
    ``ncs-des validate`` (and before ``run`` and every point of a ``sweep``
    writes anything), on an instance made with this plugin's validated
    ``Params``, once per scenario; not called during a run.  Any selected
    plugin may implement it (stage plugins and observers alike).

    A scenario this refuses is one line, with status 2, naming the scenario
    file and this plugin (and its package), and no output is written.

    :param scenario: the validated scenario (read only).
    :param world: a world built from ``[world]`` (its ``n_inputs``,
        ``n_actions``, ``controls``...), seeded with 0; never run.
    :param n_outputs: output nodes per rule, as the match stage declares.
    :param genes: the genome the representation stage declares
        (``{gene_name: GeneSpec}``).
    :return: None if the combination works; else one line saying what was
        expected and what the scenario gives, naming the keys to change
        (e.g. ``learner.plugins.reinforce = "x": needs representation = "rbf"``).
        Used.
    """


# --------------------------------------------------------------------------
# Observers and the life cycle: every registered implementation is called.
# --------------------------------------------------------------------------
@observer_hook
def ncs_run_start(learner: LearnerView, world: World, run_index: int, context: RunContext) -> None:
    """A run is about to start: the population is seeded, nothing has acted.
    Per-run set-up that needs the world (e.g. its ``tick_seconds``) goes here.

    :param learner: the learner.
    :param world: the run's world.
    :param run_index: the replicate, ``0 .. run.runs - 1``.
    :param context: where and what the run is (:class:`~ncs_des.plugins.context.RunContext`:
        its history, partial folder, replicate, and in a study its point); an
        observer names its own files from it, so that no two runs share one.
    :return: nothing; ignored.
    """


@observer_hook
def ncs_step(learner: LearnerView, ctx: StepContext) -> None:
    """A decision step finished (reinforcement and discovery done).  Keep it
    cheap: it runs every step.

    :param learner: the learner.
    :param ctx: the step's decision, with its outcome.
    :return: nothing; ignored.
    """


@observer_hook
def ncs_trial_end(learner: LearnerView, record: Mapping[str, Any]) -> None:
    """A trial ended.

    :param learner: the learner.
    :param record: the trial's statistics, the values the history stores under
        ``runs/<i>/trials/`` (and ``trial_arrays/``, ``trajectories/``, and with
        ``record.actions_every`` set, every trial's ``action_log``); a
        read-only mapping whose arrays are read-only, the same for every observer.
    :return: nothing; ignored.
    """


@observer_hook
def ncs_change(learner: LearnerView, world: World, change: ChangeBase, trial: int, index: int, time: float) -> None:
    """A scheduled non-stationary change was applied.  An implementation may
    take only some of the parameters (``index`` and ``time`` came later).

    :param learner: the learner.
    :param world: the world, changed.
    :param change: the change (its ``kind`` and keys).
    :param trial: the trial it fired in: for ``at_trial``, the trial it was
        applied before; for ``at_time``, the trial running (or about to start)
        when its time came.
    :param index: its place in the scenario's ``[[changes]]``, from 0.
    :param time: when it was applied, in simulated seconds since the run
        began (``at_time`` rounded to the world's tick, or later when it came
        due during a reflex).
    :return: nothing; ignored.
    """


@state_hook
def ncs_checkpoint(learner: LearnerView) -> Any:
    """A checkpoint is being written, between two trials: return this plugin's
    per-run state as data (None for nothing to save).  Stage plugins and
    observers alike.

    Data is what a checkpoint holds without running code when read
    (:mod:`ncs_des.runs.statedata`): None, bools, ints, floats, strs, lists
    and str-keyed dicts of them, and numpy arrays of numbers (not numpy
    scalars: ``int(x)``, or a 0-d array).  Anything else (an object, a set, a
    tuple key) stops the run at this checkpoint, in one line naming the
    plugin and this hook.

    :param learner: the learner.
    :return: the state; given back to :func:`ncs_restore` of the same plugin
        when the run resumes (tuples as lists).  Used.
    """


@state_hook
def ncs_restore(learner: LearnerView, state: Any) -> None:
    """A run resumes from a checkpoint: take back what :func:`ncs_checkpoint`
    returned.  Called after ``ncs_run_start``, before the first trial run
    again; only for plugins that saved a state.

    :param learner: the learner, restored.
    :param state: what this plugin's ``ncs_checkpoint`` returned, read back
        from the file as data (tuples as lists).  The file may have been
        edited: raise ``ValueError``, ``KeyError`` or ``TypeError`` on a state
        this plugin does not save, and the resume is refused in one line.
    :return: nothing; ignored.
    """


@observer_hook
def ncs_run_end(learner: LearnerView, world: World, run_index: int) -> None:
    """The run finished (or was stopped by an error); flush what you hold.

    :param learner: the learner.
    :param world: the run's world.
    :param run_index: the replicate.
    :return: nothing; ignored.
    """


# --------------------------------------------------------------------------
# The tables every list of hooks is derived from.
# --------------------------------------------------------------------------
#: ``{hook name: category}`` of every hookspec above, in the order of this file
CATEGORY: dict[str, str] = {
    name: getattr(function, "ncs_category", "")  # "": declared without a category (a test finds it)
    for name, function in list(globals().items())
    if name.startswith("ncs_") and hasattr(function, PROJECT + "_spec")
}
#: ``{hook name: stage name}`` of every stage hook, in the order of this file
STAGE_OF: dict[str, str] = {name: globals()[name].ncs_stage for name, category in CATEGORY.items() if category == STAGE}


def hooks_of(category: str) -> tuple[str, ...]:
    """The hooks of ``category``, in the order of this file."""
    return tuple(name for name, c in CATEGORY.items() if c == category)
