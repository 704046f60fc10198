"""The birth log: one row for every rule ever written into the rule-base.

The learner writes rules in two places only -- the initial rule-base and
:meth:`~ncs_des.learner.Learner.replace` (covering, the GA, any plugin that
makes rules) -- and at each it adds the newcomers' rows here.  A row
(:data:`BIRTH_DTYPE`) holds the rule's ``id`` and ``parents`` (-1: none), the
``operator`` that made it (``init``, ``cover``, ``ga`` or a plugin's own
name), the ``trial`` and ``step`` of its birth, the ``row`` it took, the
``replaced_id`` and ``replaced_fitness`` of the rule it overwrote (that rule's
death; -1 and NaN for the initial rules), and its ``fitness``, ``hidden``
count and ``mu``, ``psi``, ``omega`` as it entered.  With the snapshots this
is the whole genealogy of a run.

The history writer drains the log at each write of a segment (so it is
empty at every checkpoint) into ``runs/<i>/births/``.
"""

from __future__ import annotations

import numpy as np

#: one birth: see the module docstring (``parents``: the ids of the rules it was copied from)
BIRTH_DTYPE = np.dtype([
    ("id", np.int64), ("parents", np.int64, (2,)), ("operator", "S32"), ("trial", np.int64), ("step", np.int64),
    ("row", np.int64), ("replaced_id", np.int64), ("replaced_fitness", np.float64), ("fitness", np.float64),
    ("hidden", np.int64), ("mu", np.float64), ("psi", np.float64), ("omega", np.float64),
])  # fmt: skip
NO_BIRTHS = np.zeros(0, dtype=BIRTH_DTYPE)
NO_BIRTHS.flags.writeable = False


class BirthLog:
    """The births since the last :meth:`drain`; ``enabled`` False records none.

    :meth:`add` keeps references to what it is given (the caller hands over
    arrays it no longer changes) and :meth:`drain` builds the rows, so a GA
    event costs one list append and the rows are built once per write."""

    def __init__(self, enabled: bool = True):
        self.enabled = enabled
        self._events: list[tuple] = []

    def add(self, rows, batch, operator: str, trial: int, step: int, first_id: int, replaced) -> None:
        """The rules of ``batch`` were just written at ``rows`` with ids
        ``first_id ..``; ``replaced``: ``(ids, fitness)`` of the rules at
        ``rows`` just before (copies; ignored for ``operator`` ``"init"``)."""
        self._events.append((rows, batch.parents, batch.traits, batch.hidden, operator, trial, step, first_id, *replaced))

    def drain(self) -> np.ndarray:
        """The births since the last call, in the order they happened; the log is then empty."""
        events, self._events = self._events, []
        if not events:
            return NO_BIRTHS
        n = sum(len(e[3]) for e in events)
        out = np.empty(n, dtype=BIRTH_DTYPE)
        k = 0
        for rows, parents, traits, hidden, operator, trial, step, first_id, old_ids, old_fitness in events:
            end = k + len(hidden)
            part = out[k:end]
            part["id"] = np.arange(first_id, first_id + len(hidden))
            part["parents"], part["operator"], part["trial"], part["step"], part["row"] = parents, operator, trial, step, rows
            part["fitness"], part["mu"], part["psi"], part["omega"] = traits
            part["hidden"] = hidden
            if operator == "init":
                part["replaced_id"], part["replaced_fitness"] = -1, np.nan
            else:
                part["replaced_id"], part["replaced_fitness"] = old_ids, old_fitness
                if len(hidden) > 1 and len(set(np.asarray(rows).tolist())) < len(hidden):
                    _own_batch(part)
            k = end
        return out

    def clear(self) -> None:
        """Forget the births not yet drained (a restored learner's own seeding)."""
        self._events = []


def _own_batch(part: np.ndarray) -> None:
    """The rows of one batch repeat a row: each repeat replaced the newcomer written there before it."""
    for j in range(1, len(part)):
        earlier = np.flatnonzero(part["row"][:j] == part["row"][j])
        if len(earlier):
            e = earlier[-1]
            part["replaced_id"][j], part["replaced_fitness"][j] = part["id"][e], part["fitness"][e]
