"""Where a GA event's two offspring go: :func:`place` writes them over the
rows deletion chose, and :func:`without` takes overwritten rows out of a set
([A]-1 must not pay a newcomer for what its predecessor did)."""

from __future__ import annotations

import numpy as np

from .jit import kernel


@kernel
def place(written, genome, traits, hidden, parents, birth, ids, next_id, step, born):
    """Write the offspring of ``born`` (``(genome, traits, hidden, parents,
    old_ids, old_fitness)``, as :func:`~.step.learn` fills it) at rows
    ``written``, with ids ``next_id ..`` and birth ``step``, one after the
    other (a repeated row keeps its last newcomer); ``old_ids`` and
    ``old_fitness`` get the ids and fitness of the rules they replace."""
    kid_genome, kid_traits, kid_hidden, kid_parents, old_ids, old_fitness = born
    for j in range(len(written)):
        old_ids[j] = ids[written[j]]
        old_fitness[j] = traits[0, written[j]]
    for j in range(len(written)):
        row = written[j]
        genome[row] = kid_genome[j]
        traits[:, row] = kid_traits[:, j]
        hidden[row] = kid_hidden[j]
        parents[row] = kid_parents[j]
        birth[row] = step
        ids[row] = next_id + j


@kernel
def without(rows, written):
    """``rows`` less the ``written`` ones, in order."""
    keep = np.ones(len(rows), dtype=np.bool_)
    for i in range(len(rows)):
        for w in written:
            keep[i] &= rows[i] != w
    return rows[keep]
