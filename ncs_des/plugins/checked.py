"""Checked stages: a third-party stage's call, with its answer checked.

:func:`checked` wraps the call of one stage hook (its
:mod:`~.signatures` Protocol) in a function of the same interface that checks
what the plugin returns before anything uses it: an action in
``0 .. n_actions - 1``, rows of the rule-base, ``n`` parents or victims,
arrays of the shapes the hooks promise (:mod:`ncs_des.kernel.guard`).  A
breach is :class:`~ncs_des.errors.ContractBroken` naming the plugin, its
package and its hook (``who``).  The checks are cheap tests first (a type and
a range, an identity) and the full check only when one fails.

:class:`~.calling.Stages` chooses the checked call, when the run is built,
for a stage a third-party plugin serves (or wraps); a built-in plugin's stage
is called as it is, so the learner reads as the algorithm.  A stage without a
check here (``ncs_gene_specs``, ``ncs_mutate``, ``ncs_construct``: the
rule-base checks a layout, and offspring are checked when written) is called
as it is.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ..errors import ContractBroken
from ..kernel import guard

ndarray = np.ndarray


def broken(who: str, problem: str | None) -> None:
    """Raise :class:`ContractBroken` blaming ``who`` for ``problem``, if any."""
    if problem is not None:
        raise ContractBroken(f"returned a bad value: {problem}", who)


def rows_ok(rows, size: int, n: int | None = None) -> bool:
    """The cheap test of rows a stage returned: a 1-D integer array of ``n``
    (if given) rows of a rule-base of ``size``.  False: ask :func:`~ncs_des.kernel.guard.rows_problem`."""
    if type(rows) is ndarray and rows.ndim == 1 and rows.dtype.kind in "iu" and (n is None or len(rows) == n):
        if not len(rows):
            return True
        low, high = guard.bounds(rows)
        return low >= 0 and high < size
    return False


def _rows(who: str, rows, size: int, n: int | None = None):
    if not rows_ok(rows, size, n):
        broken(who, guard.rows_problem(rows, size, n))
    return rows


def _n_outputs(call, who):
    def n_outputs(*, params, n_actions):
        n = call(params=params, n_actions=n_actions)
        if guard.count_problem(n) is not None or not n:
            broken(who, f"expected a whole number of output nodes >= 1, got {n!r}")
        return n

    return n_outputs


def _forward(call, who):
    def forward(*, learner, genes, hidden, inputs):
        out = call(learner=learner, genes=genes, hidden=hidden, inputs=inputs)
        shape = (len(inputs), len(hidden), learner.n_outputs)
        if type(out) is not ndarray or out.shape != shape:
            broken(who, guard.array_problem(out, shape, "fiub", "activations (inputs, rules, outputs)"))
        return out

    return forward


def _match(call, who):
    def match(*, learner, outputs):
        acts = call(learner=learner, outputs=outputs)
        shape = outputs.shape[:-1]
        if type(acts) is ndarray and acts.shape == shape and acts.dtype.kind in "iu":
            if not acts.size:
                return acts
            low, high = guard.bounds(acts)
            if low >= -1 and high < learner.n_actions:
                return acts
        broken(who, guard.advocacy_problem(acts, shape, learner.n_actions))
        return acts

    return match


def _cover(call, who):
    def cover(*, learner, ctx):
        rows = call(learner=learner, ctx=ctx)
        return rows if rows is None else _rows(who, rows, learner.pop.size)

    return cover


def _select_action(call, who):
    def select_action(*, learner, ctx):
        action = call(learner=learner, ctx=ctx)
        if type(action) is not int or not 0 <= action < learner.n_actions:
            broken(who, guard.action_problem(action, learner.n_actions))
        return action

    return select_action


def _continue(call, who):
    def continue_(*, learner, ctx, x):
        action, chosen = ctx.action, ctx.action_set
        keep = call(learner=learner, ctx=ctx, x=x)
        if type(keep) is not bool:
            broken(who, guard.flag_problem(keep))
        if ctx.action is not action:
            problem = guard.action_problem(ctx.action, learner.n_actions)
            broken(who, problem and f"ctx.action: {problem}")
        if ctx.action_set is not chosen and not rows_ok(ctx.action_set, learner.pop.size):
            problem = guard.rows_problem(ctx.action_set, learner.pop.size)
            broken(who, problem and f"ctx.action_set: {problem}")
        return keep

    return continue_


def _reinforce(call, who):
    def reinforce(*, learner, ctx):
        carried = call(learner=learner, ctx=ctx)
        if carried is not None and carried is not ctx.action_set and (type(carried) is not ndarray or len(carried)
                                                                        or carried.dtype.kind not in "iu"):
            _rows(who, carried, learner.pop.size)  # (an empty integer array, the end of a chain, needs no more)
        return carried

    return reinforce


def _discover(call, who):
    def discover(*, learner, ctx):
        events = call(learner=learner, ctx=ctx)
        if events is not None and (type(events) is not int or events < 0):
            broken(who, guard.count_problem(events))
        return events

    return discover


def _select_parents(call, who):
    def select_parents(*, learner, n):
        return _rows(who, call(learner=learner, n=n), learner.pop.size, n)

    return select_parents


def _select_deletion(call, who):
    def select_deletion(*, learner, n, incoming):
        return _rows(who, call(learner=learner, n=n, incoming=incoming), learner.pop.size, n)

    return select_deletion


#: ``{stage hook: make(call, who) -> the checked call}`` of every stage hook whose answer is checked
CHECKS: dict[str, Callable[[Any, str], Any]] = {
    "ncs_forward": _forward,
    "ncs_match": _match,
    "ncs_n_outputs": _n_outputs,
    "ncs_cover": _cover,
    "ncs_select_action": _select_action,
    "ncs_continue": _continue,
    "ncs_reinforce": _reinforce,
    "ncs_discover": _discover,
    "ncs_select_parents": _select_parents,
    "ncs_select_deletion": _select_deletion,
}


def checked(hook: str, call, who: str):
    """``call`` of stage ``hook``, its answer checked (blamed on ``who``);
    ``call`` itself for a hook without a check."""
    make = CHECKS.get(hook)
    return call if make is None else make(call, who)
