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

#: the longest operator name, in bytes of UTF-8 (``Learner.replace`` refuses a longer one)
OPERATOR_BYTES = 32
#: one birth: see the module docstring (``parents``: the ids of the rules it was copied from)
BIRTH_DTYPE = np.dtype([
    ("id", np.int64), ("parents", np.int64, (2,)), ("operator", f"S{OPERATOR_BYTES}"), ("trial", np.int64),
    ("step", np.int64),
    ("row", np.int64), ("replaced_id", np.int64), ("replaced_fitness", np.float64), ("fitness", np.float64),
    ("hidden", np.int64), ("mu", np.float64), ("psi", np.float64), ("omega", np.float64),
])  # fmt: skip
NO_BIRTHS = np.zeros(0, dtype=BIRTH_DTYPE)
NO_BIRTHS.flags.writeable = False


class BirthLog:
    """The births since the last :meth:`drain`; ``enabled`` False records none.

    :meth:`add` keeps references to what it is given (the caller hands over
    arrays it no longer changes) and :meth:`drain` builds all the rows at once,
    so a GA event costs one list append and a write a few array operations."""

    def __init__(self, enabled: bool = True):
        self.enabled = enabled
        self._events: list[tuple] = []

    def add(self, rows, batch, operator: str, trial: int, step: int, first_id: int, replaced) -> None:
        """The rules of ``batch`` were just written at ``rows`` with ids
        ``first_id ..``; ``replaced``: ``(ids, fitness)`` of the rules at
        ``rows`` just before (copies; ignored for ``operator`` ``"init"``)."""
        self.add_rows(rows, batch.parents, batch.traits, batch.hidden, operator, trial, step, first_id, replaced)

    def add_rows(self, rows, parents, traits, hidden, operator: str, trial: int, step: int, first_id: int,
                 replaced) -> None:
        """:meth:`add` of a batch given by its parents ``(n, 2)``, traits
        ``(n_traits, n)`` and hidden counts ``(n,)``."""
        self._events.append((rows, parents, traits, hidden, operator, trial, step, first_id, *replaced))

    def drain(self) -> np.ndarray:
        """The births since the last call, in the order they happened; the log is then empty."""
        events, self._events = self._events, []
        if not events:
            return NO_BIRTHS
        (rows, parents, traits, hidden, operators, trials, steps, firsts, old_ids,
         old_fitness) = zip(*events, strict=True)
        sizes = np.array([len(h) for h in hidden])
        starts = np.cumsum(sizes) - sizes
        event = np.repeat(np.arange(len(events)), sizes)  # each birth's event
        out = np.empty(int(sizes.sum()), dtype=BIRTH_DTYPE)
        out["id"] = np.asarray(firsts)[event] + np.arange(len(out)) - starts[event]
        out["parents"], out["row"], out["hidden"] = (np.concatenate(parents), np.concatenate(rows),
                                                     np.concatenate(hidden))
        out["operator"] = np.array([op.encode() for op in operators], dtype=BIRTH_DTYPE["operator"])[event]
        out["trial"], out["step"] = np.asarray(trials)[event], np.asarray(steps)[event]
        out["fitness"], out["mu"], out["psi"], out["omega"] = np.concatenate(traits, axis=1)[:4]
        seeded = (np.array(operators) == "init")[event]
        out["replaced_id"] = np.where(seeded, -1, np.concatenate(old_ids))
        out["replaced_fitness"] = np.where(seeded, np.nan, np.concatenate(old_fitness))
        # (event, row): unique unless a batch repeats a row
        key = np.sort(event * (int(out["row"].max()) + 1) + out["row"])
        for k in np.unique(key[1:][key[1:] == key[:-1]] // (int(out["row"].max()) + 1)):
            _own_batch(out[starts[k] : starts[k] + sizes[k]])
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
