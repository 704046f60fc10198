"""A trial's moves in one compiled call: the paper's NCS in a world of
one-tick moves given as tables (a grid maze), where every stage is built in.

:func:`moves` repeats, move after move, what the kernel's trial loop and the
learner do for one decision of the fused step (:mod:`.step`): the match
cache's lookup (its row of advocated actions, recomputed first for the rows
the GA overwrote, with the MLP's forward pass and ``extra_node`` matching),
covering's trigger, :func:`~.step.decide`, the world's move from its table,
the trial's counts, and :func:`~.step.learn`.  It stops, and hands back to
Python, where the trial ends, before a decision it cannot take (an input
the cache has not seen, or covering), after ``limit`` moves, or when its
birth buffer is full; the caller then takes that one decision the ordinary
way.  Each stage is the kernel the stage-by-stage path calls, in the same
order on the same stream: the two give the same bits.
"""

from __future__ import annotations

import numpy as np

from .forward import gather, mlp
from .jit import kernel
from .matching import extra_node, match_set
from .offspring import without
from .step import decide, learn, needs_cover
from .xcs import P_EXPLORE, PREDICTION, reinforce, reproduce
from .xcs import select_action as xcs_select_action

#: why :func:`moves` stopped
ENDED, SLOW, LIMIT = range(3)
#: the credit of :func:`moves`: the ZCS of :mod:`.step` (roulette, bucket brigade, ZCS GA), or the
#: accuracy-based NCS of :mod:`.xcs` (prediction array, XCS update, the GA in the credited sets)
ZCS, XCS = range(2)
#: the counters of a run of moves, by position in ``counts`` (``CELL``: the
#: world's state; ``STEP``: the learner's step count; ``TRIAL_STEPS``...: the
#: trial's; ``GOALS``...: the causes of the moves' ends; ``EVENTS``: GA events
#: in the birth buffer)
(CELL, STEP, NEXT_ID, GA_EVENTS, TRIAL_STEPS, MATCH_SUM, ACTION_SUM, MOVED, GOALS, STEP_LIMITS, REACHED, EVENTS,
 PENDING) = range(13)
#: the MLP's genome layout and matching, by position in ``net``: the first
#: column of ``w_hidden`` and ``w_out``, ``hidden_max``, inputs + 1, outputs,
#: bias (1 or 0)
WH_START, WO_START, H, WIDTH, N_OUT, BIAS = range(6)


@kernel
def advocate(genome, hidden, rows, inputs, net, threshold, table):
    """Recompute ``table[u, rows]`` for every input ``u``: rules ``rows``'
    MLP outputs (:func:`~.forward.mlp`), then ``extra_node`` matching."""
    k = len(rows)
    n_hidden, width, n_out = net[H], net[WIDTH], net[N_OUT]
    w_hidden = gather(genome, rows, net[WH_START], n_hidden * width).reshape((k, n_hidden, width))
    w_out = gather(genome, rows, net[WO_START], n_out * (n_hidden + 1)).reshape((k, n_out, n_hidden + 1))
    out = mlp(w_hidden, w_out, hidden[rows], inputs, net[BIAS] == 1)
    acts = extra_node(np.ascontiguousarray(out.transpose((2, 0, 1))), threshold)
    for u in range(len(inputs)):
        for j in range(k):
            table[u, rows[j]] = acts[u, j]


@kernel
def _event(counts, log, pending, n_slots, written, born, step):
    """A GA event of ``step`` wrote its offspring (``born``) at ``written``, with
    ids from ``counts[NEXT_ID]``: into the birth buffer, and the rows into ``pending``."""
    rows_log, parents_log, traits_log, hidden_log, old_ids_log, old_fitness_log, step_log, first_log = log
    kid_genome, kid_traits, kid_hidden, kid_parents, old_ids, old_fitness = born
    e = counts[EVENTS]
    rows_log[e] = written
    parents_log[e] = kid_parents
    traits_log[e] = kid_traits
    hidden_log[e] = kid_hidden
    old_ids_log[e] = old_ids
    old_fitness_log[e] = old_fitness
    step_log[e] = step
    first_log[e] = counts[NEXT_ID]
    counts[EVENTS] = e + 1
    counts[GA_EVENTS] += 1
    counts[NEXT_ID] += len(written)
    if n_slots:
        for j in range(len(written)):
            pending[counts[PENDING]] = written[j]
            counts[PENDING] += 1


@kernel
def moves(counts, reward, limit, max_steps, slot_of, targets, goal_reward, table, cached, pending, prev_action_set,
          explore, net, threshold, traits, genome, hidden, parents, birth, ids, zcs, ga, phi, n_actions, connected,
          hidden_max, low, high, node, init_low, init_high, s, born, log, credit, xcs, at, last_reward):
    """Take up to ``limit`` moves of a trial from state ``counts[CELL]``;
    return ``(why stopped, [A]-1, the last action)``.

    ``counts``: the counters above, updated in place; ``reward``: the trial's
    reward so far, one float, summed into in order; ``max_steps``: the
    trial's decision cap (0: none); ``slot_of[state]``: the cache row of a
    state's input (-1: not cached); ``targets[state, action]``: the state a
    move leads to, -1 for the goal, which pays ``goal_reward``; ``table``,
    ``cached``: the match cache's rows and inputs; ``pending``: rows to
    recompute before the next lookup (``counts[PENDING]`` of them; each step
    recomputes them first, so a call leaves at most a step's four);
    ``log``: the birth buffer, one entry per GA event (rows written, their
    offspring's parents, traits and hidden counts, the replaced ids and
    fitness, the step and first id), ``counts[EVENTS]`` of them filled;
    ``credit``: :data:`ZCS` (``zcs``, ``ga``: :func:`~.step.learn`'s) or
    :data:`XCS` (``xcs``, ``at``, ``last_reward``: :func:`~.xcs.reinforce`'s
    and :func:`~.xcs.reproduce`'s).  The rest are :func:`~.step.learn`'s."""
    f = traits[0]
    n_slots = len(cached)
    capacity = len(log[6])
    action = -1
    for _ in range(limit):
        if counts[PENDING]:
            rows = np.unique(pending[:counts[PENDING]])
            advocate(genome, hidden, rows, cached, net, threshold, table)
            counts[PENDING] = 0
        cell = counts[CELL]
        slot = slot_of[cell]
        if slot < 0:
            return SLOW, prev_action_set, action
        match, match_actions = match_set(table[slot])
        if needs_cover(f, match, phi):
            return SLOW, prev_action_set, action
        if credit == ZCS:
            action, _, in_a, action_set = decide(f, match, match_actions, n_actions, explore, s)
        else:
            action = xcs_select_action(traits[at[PREDICTION]], f, match, match_actions, n_actions, explore,
                                       xcs[P_EXPLORE], s)
            in_a = match_actions == action
            action_set = match[in_a]
        target = targets[cell, action]
        terminated = target < 0
        paid = goal_reward if terminated else 0.0
        counts[MATCH_SUM] += len(match)
        counts[ACTION_SUM] += len(action_set)
        limited = not terminated and max_steps > 0 and counts[TRIAL_STEPS] + 1 >= max_steps
        counts[TRIAL_STEPS] += 1
        reward[0] += paid
        if terminated:
            counts[GOALS] += 1
        elif limited:
            counts[STEP_LIMITS] += 1
        else:
            counts[MOVED] += 1
        counts[REACHED] = terminated
        step = counts[STEP]
        if credit == ZCS:
            prev_action_set, events, written = learn(
                traits, genome, hidden, parents, birth, ids, counts[NEXT_ID], step, action_set, prev_action_set,
                match, in_a, zcs, paid, terminated, explore, ga, connected, hidden_max, low, high, node, init_low,
                init_high, s, born)
            if events:
                _event(counts, log, pending, n_slots, written, born, step)
        else:
            previous = prev_action_set
            prev_action_set, credited_previous, credited_now = reinforce(
                traits, at, previous, action_set, match, match_actions, n_actions, paid, terminated, last_reward, xcs)
            for k in range(2 if explore else 0):  # the GA in each set credited: [A]-1, then [A] at the goal
                if credited_previous if k == 0 else credited_now:
                    written = reproduce(traits, at, genome, hidden, parents, birth, ids, counts[NEXT_ID], step,
                                        previous if k == 0 else action_set, xcs, connected, hidden_max, low, high,
                                        node, init_low, init_high, s, born)
                    if len(written):
                        _event(counts, log, pending, n_slots, written, born, step)
                        prev_action_set = without(prev_action_set, written)
        counts[STEP] = step + 1
        if not terminated:
            counts[CELL] = target
        if terminated or limited:
            return ENDED, prev_action_set, action
        if counts[EVENTS] + 2 > capacity:
            return LIMIT, prev_action_set, action
    return LIMIT, prev_action_set, action
