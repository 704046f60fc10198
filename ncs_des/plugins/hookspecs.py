"""Hook specifications: the contract of every learner stage and observer.

Every stage of the learner is a hook, and the built-in NCS is nothing but a set
of ordinary plugins implementing them (see ``ncs_des.plugins.builtin``).  A
scenario names, for each stage, which registered plugin serves it
(``[learner.plugins]``); only that plugin's implementation is registered for the
run, so a stage hook has exactly one implementation (plus any wrappers).

Stage hooks are ``firstresult`` and are called **once per step on whole
arrays**, never once per rule: the population is a struct of arrays
(:class:`ncs_des.population.Population`) and an implementation works on it with
numpy.  Observer hooks are called for every registered observer plugin.

Arguments are passed by keyword; an implementation may accept any subset of
the arguments named here (pluggy's rule), so keep names stable.

Conventions used below:

``learner``
    the :class:`ncs_des.learner.Learner`: ``learner.pop`` (the arrays),
    ``learner.params`` (validated scenario parameters), ``learner.rng``
    (the run's ``numpy.random.Generator``), ``learner.n_actions``.
``ctx``
    the :class:`ncs_des.kernel.events.StepContext` of the current decision:
    ``ctx.x`` (input), ``ctx.match`` (row indices of [M]), ``ctx.match_actions``
    (the action each advocates), ``ctx.action``, ``ctx.action_set`` ([A] rows),
    ``ctx.outcome`` (what the world answered, after acting) and ``ctx.explore``.
``batch``
    a :class:`ncs_des.population.RuleBatch`: rules not (yet) in the population,
    e.g. offspring, as arrays with a leading rule axis, modified in place.
"""

from __future__ import annotations

import pluggy

PROJECT = "ncs_des"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


# --------------------------------------------------------------------------
# Stage: representation (what a rule is and how it processes an input)
# --------------------------------------------------------------------------
@hookspec(firstresult=True)
def ncs_gene_specs(params, n_inputs: int, n_outputs: int):
    """Return ``{gene_name: GeneSpec}`` (:class:`ncs_des.population.GeneSpec`):
    each gene array's shape (without the rule axis), which axis is indexed by
    hidden node (``None`` if none; entries past ``hidden_max`` on that axis,
    such as an output bias, are always connected), its uniform seeding range
    and its bounds after mutation.  Seeding, masking of disconnected nodes,
    mutation and constructivism all work from this, whatever the representation.
    """


@hookspec(firstresult=True)
def ncs_forward(learner, genes: dict, hidden, inputs):
    """Return output activations, shape ``(n_inputs, n_rules, n_outputs)``.

    ``genes`` is a dict of gene arrays with a leading rule axis, ``hidden`` the
    rules' connected hidden counts (nodes at index >= count contribute nothing),
    ``inputs`` an array ``(n_inputs, input_width)``.  Called on match-cache
    misses and for replaced rows, not per rule.
    """


# --------------------------------------------------------------------------
# Stage: matching
# --------------------------------------------------------------------------
@hookspec(firstresult=True)
def ncs_match(learner, outputs):
    """Turn outputs ``(..., n_outputs)`` into advocated actions ``(...)`` as an
    integer array, ``-1`` where the rule does not match.  Pure function of the
    outputs: its result is cached per distinct input."""


@hookspec(firstresult=True)
def ncs_n_outputs(params, n_actions: int):
    """Return how many output nodes a rule needs for ``n_actions`` actions under
    this matching rule (e.g. one extra "not for me" node)."""


# --------------------------------------------------------------------------
# Stage: covering
# --------------------------------------------------------------------------
@hookspec(firstresult=True)
def ncs_cover(learner, ctx):
    """Decide whether [M] needs covering and, if so, insert new rule(s) that
    match ``ctx.x``.  Return the rows written (an int array, empty if none).
    The learner rebuilds [M] when rows are returned."""


# --------------------------------------------------------------------------
# Stage: action selection
# --------------------------------------------------------------------------
@hookspec(firstresult=True)
def ncs_select_action(learner, ctx):
    """Return the action (int) to perform, given [M] in ``ctx``.  ``ctx.explore``
    is False in the exploit phase (deterministic selection expected)."""


# --------------------------------------------------------------------------
# Stage: continuation (worlds whose actions last; T-NCS, paper section 8.1)
# --------------------------------------------------------------------------
@hookspec(firstresult=True)
def ncs_continue(learner, ctx, x):
    """The running action's sensors were sampled (input ``x``): return True to
    continue the action, False to drop it.

    May change ``ctx.action_set`` (e.g. remove the rules that no longer match)
    and ``ctx.action`` (the action the remaining rules now advocate), and pay
    any tax on the rules it removes.  Reinforcement then sees the final
    ``ctx.action_set`` when the action ends.  Only called by worlds with
    continuous-duration actions (the arena); grid moves are never sampled."""


# --------------------------------------------------------------------------
# Stage: reinforcement
# --------------------------------------------------------------------------
@hookspec(firstresult=True)
def ncs_reinforce(learner, ctx):
    """Update fitness after the world answered ``ctx.outcome`` for ``ctx.action``.

    Owns the previous action set ``learner.prev_action_set`` (set it to the
    rows that should be paid next time, or an empty array at trial end).
    ``ctx.outcome.duration`` is the action's length in world ticks
    (``learner.tick_seconds`` each) and ``ctx.trial_time`` the trial's time
    at the decision, for time-discounted (semi-Markov) schemes.
    Return value ignored."""


# --------------------------------------------------------------------------
# Stage: discovery (the genetic algorithm) and its sub-stages
# --------------------------------------------------------------------------
@hookspec(firstresult=True)
def ncs_discover(learner, ctx):
    """Decide whether to run the GA now and run it (via the parent selection,
    mutation, constructivism and deletion hooks).  Called after reinforcement
    on every step (``ctx.outcome`` set) and once at trial end with
    ``ctx.trial_end`` True.  Return the number of GA invocations performed."""


@hookspec(firstresult=True)
def ncs_select_parents(learner, n: int):
    """Return ``n`` parent rows (int array), chosen over the whole rule-base."""


@hookspec(firstresult=True)
def ncs_mutate(learner, batch):
    """Mutate the offspring ``batch`` in place (including any self-adaptive
    rates it carries).  Return value ignored."""


@hookspec(firstresult=True)
def ncs_construct(learner, batch):
    """Apply constructivism to the offspring ``batch`` in place (connect or
    disconnect hidden nodes).  Return value ignored."""


@hookspec(firstresult=True)
def ncs_select_deletion(learner, n: int, incoming):
    """Return ``n`` rows to overwrite (int array).

    ``incoming`` is ``None`` for ``n`` independent draws over the rule-base as
    it is, or the :class:`RuleBatch` of the ``n`` rules about to be written:
    then the rules replace one after the other, so draw ``j`` must treat the
    rows drawn before it as already holding incoming rules ``0 .. j-1`` (a
    later newcomer may overwrite an earlier one)."""


# --------------------------------------------------------------------------
# Observers: every registered implementation is called.
# --------------------------------------------------------------------------
@hookspec
def ncs_run_start(learner, world, run_index: int):
    """A run is about to start: the population is seeded, nothing has acted."""


@hookspec
def ncs_step(learner, ctx):
    """A decision step finished (reinforcement and discovery done).  Keep it
    cheap: it runs every step."""


@hookspec
def ncs_trial_end(learner, record: dict):
    """A trial ended; ``record`` holds its per-trial statistics (the values the
    history stores under ``runs/<i>/trials/``)."""


@hookspec
def ncs_change(learner, world, change, trial: int):
    """A scheduled non-stationary change was applied before ``trial``."""


@hookspec
def ncs_run_end(learner, world, run_index: int):
    """The run finished (or was stopped); flush what you hold."""
