"""One compiled step of the paper's NCS, where every stage is the built-in
default (:class:`ncs_des.learner.fused.FusedStep` decides when):
roulette action selection over [M], the ZCS bucket brigade, and the ZCS
genetic algorithm with fitness-roulette parents, self-adaptive mutation, no
or self-adaptive constructivism and inverse-fitness-roulette deletion.  Each is the same
kernel the built-in plugin calls on its own (:mod:`.roulette`,
:mod:`.bucket`, :mod:`.mutation`), composed here without a return to Python
between stages, so the fused step and the stage-by-stage one give the same
bits.  Forward passes and covering stay with the representation's and the
covering plugin's code (the match cache calls the one, and :func:`decide`
only says when the other is needed).
"""

from __future__ import annotations

import numpy as np

from .bucket import pay_and_tax
from .constructivism import construct
from .jit import kernel
from .mutation import mutate_genes, self_adapt
from .offspring import place, without
from .roulette import select_action, victims, wheel
from .stream import random
from .sums import total

# GA settings, by position in the ``ga`` array of :func:`learn` (CONSTRUCT: 1.0 for self-adaptive
# constructivism, 0.0 for none)
GA_RATE, RATE_MAX, STEP, CONSTRUCT, CONSTRUCT_RATE_MAX = range(5)


@kernel
def needs_cover(f, match, phi):
    """Covering's trigger: [M] empty, or its fitness below ``phi`` times the mean."""
    mean = total(f) / len(f)
    return len(match) == 0 or not total(f[match]) >= phi * mean


@kernel
def decide(f, match, match_actions, n_actions, explore, s):
    """``(action, [M]'s fitness, in-[A] mask, [A])`` of a step whose [M] is settled."""
    fm = f[match]
    action = select_action(match_actions, fm, n_actions, explore, s)
    in_a = match_actions == action
    return action, fm, in_a, match[in_a]


@kernel
def learn(traits, genome, hidden, parents, birth, ids, next_id, step, action_set, prev_action_set, match,
          in_action_set, zcs, reward, terminated, explore, ga, connected, hidden_max, low, high, node, init_low,
          init_high, s, born):
    """Reinforce, then (``explore``) maybe one GA event; returns ``([A]-1 for
    the next step, GA events, rows written or an empty array)``.

    ``zcs``: ``(beta, gamma, tau)``; ``ga``: ``(ga_rate, rate_max, step,
    constructs, constructivism's rate_max)``; ``node``, ``init_low``,
    ``init_high``: the genome layout's columns (constructivism's new nodes);
    ``born``: scratch where an event leaves its offspring for the birth log
    (``genome``, ``traits``, ``hidden``, ``parents``) and the ids and fitness
    of the rules they replaced."""
    f = traits[0]
    pay_and_tax(f, action_set, prev_action_set, match, in_action_set, zcs[0], zcs[1], reward, zcs[2])
    carried = action_set[:0] if terminated else action_set
    written = np.empty(0, dtype=np.int64)
    if not explore or random(s) >= ga[GA_RATE]:
        return carried, 0, written
    # two offspring, each a copy of a fitness-roulette parent that gives it half its fitness
    chosen = wheel(f, 2, s)
    kid_genome, kid_traits, kid_hidden, kid_parents = born[:4]
    for j in range(2):
        row = chosen[j]
        kid_genome[j] = genome[row]
        kid_traits[:, j] = traits[:, row]
        kid_hidden[j] = hidden[row]
        kid_parents[j, 0] = ids[row]
        kid_parents[j, 1] = -1
    for j in range(2):
        f[chosen[j]] *= 0.5
        kid_traits[0, j] = f[chosen[j]]
    self_adapt(kid_traits[1], ga[RATE_MAX], s)
    mutate_genes(kid_genome, kid_hidden, kid_traits[1], connected, hidden_max, low, high, ga[STEP], s)
    if ga[CONSTRUCT]:
        construct(kid_genome, kid_hidden, kid_traits[2], kid_traits[3], node, init_low, init_high, hidden_max,
                  ga[CONSTRUCT_RATE_MAX], s)
    written = victims(f, kid_traits[0], s)
    place(written, genome, traits, hidden, parents, birth, ids, next_id, step, born)
    return without(carried, written), 1, written  # the overwritten rules leave [A]-1
