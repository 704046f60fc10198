"""Per-input cache of what every rule advocates.

A maze has few distinct inputs (Woods1: 16), so the rule-base's answer to each
input is computed once and kept as a row of a table ``(inputs, rules)`` holding
the advocated action (``-1``: no match).  Only the rows the GA or covering
overwrite are recomputed -- for all cached inputs at once -- which removes the
forward pass from almost every step.  With ``capacity = 0`` (continuous inputs,
where no input repeats) every lookup computes afresh.

The cache stores what the uncached path computes for the same rules and
input; the only possible difference is floating-point summation order in a
forward pass over a different number of rules, which can flip a rule's answer
only at an exact tie between two outputs.
"""

from __future__ import annotations

import numpy as np

from ..compiled.matching import match_set


class MatchCache:
    """``compute(rows, inputs) -> int array (len(inputs), len(rows))``.

    ``rows=None`` means the whole population.
    """

    def __init__(self, compute, population_size: int, input_width: int, capacity: int):
        self._compute = compute
        self.capacity = capacity
        self._slot: dict[bytes, int] = {}  # input bytes -> table row
        self._table = np.empty((max(capacity, 1), population_size), dtype=np.int64)
        self._inputs = np.empty((max(capacity, 1), input_width))
        self._sets: list[tuple | None] = []  # per slot: (match rows, their actions) or None when stale
        self._pending: list[int] = []  # overwritten rows not yet recomputed
        self.misses = 0
        #: grows whenever an input takes or loses a slot (a compiled caller's :meth:`slots_of` stays valid until then)
        self.generation = 0

    def clear(self) -> None:
        self._slot.clear()
        self._sets.clear()
        self._pending.clear()
        self.generation += 1

    def lookup(self, x: np.ndarray):
        """Return ``(match_rows, match_actions)`` for input ``x``."""
        if self.capacity == 0:
            self.misses += 1
            return match_set(self._compute(None, x[None, :])[0])
        if self._pending:
            self._flush()
        key = x.tobytes()
        slot = self._slot.get(key)
        if slot is None:
            self.misses += 1
            if len(self._sets) >= self.capacity:
                self.clear()
            slot = len(self._sets)
            self._slot[key] = slot
            self.generation += 1
            self._inputs[slot] = x
            self._table[slot] = self._compute(None, x[None, :])[0]
            self._sets.append(None)
        sets = self._sets[slot]
        if sets is None:
            sets = self._sets[slot] = match_set(self._table[slot])
        return sets

    def state(self) -> dict:
        """The cache's contents as arrays (a checkpoint): the cached inputs in
        slot order, their rows of the table, and the rows awaiting recomputation."""
        n = len(self._sets)
        return {
            "inputs": self._inputs[:n].copy(),
            "table": self._table[:n].copy(),
            "pending": np.array(self._pending, dtype=np.int64),
            "misses": np.array(self.misses, dtype=np.int64),
        }

    def load(self, state: dict) -> None:
        """Restore :meth:`state`: the cache answers exactly as the saved one would."""
        self.clear()
        inputs, table = state["inputs"], state["table"]
        n = len(inputs)
        self._inputs[:n] = inputs
        self._table[:n] = table
        self._slot = {self._inputs[k].tobytes(): k for k in range(n)}
        self._sets = [None] * n
        self._pending = state["pending"].tolist()
        self.misses = int(state["misses"])
        self.generation += 1

    def refresh(self, rows) -> None:
        """Mark overwritten ``rows`` for recomputation.

        Recomputation waits until the next lookup, so the two offspring of a
        GA event (and a covering rule) cost one batched forward pass."""
        if self._sets:
            self._pending.extend(rows.tolist())

    # ------------------------------------------- for a compiled caller (:mod:`.moves`)
    def slots_of(self, inputs) -> np.ndarray:
        """The table row of each of ``inputs`` (-1: not cached)."""
        slot = self._slot
        return np.array([slot.get(x.tobytes(), -1) for x in inputs], dtype=np.int64)

    def rows(self) -> tuple[np.ndarray, np.ndarray]:
        """``(table, inputs)`` of the cached inputs, live: the table for a
        compiled caller to read and recompute rows of, between
        :meth:`take_pending` and :meth:`changed`."""
        n = len(self._sets)
        return self._table[:n], self._inputs[:n]

    def take_pending(self) -> list[int]:
        """The overwritten rows awaiting recomputation, which the caller now
        owns: it recomputes them in :meth:`rows`' table before its next read
        of it, and says so with :meth:`changed`."""
        pending, self._pending = self._pending, []
        return pending

    def changed(self, pending) -> None:
        """A compiled caller recomputed rows of :meth:`rows`' table, and leaves
        the overwritten rows ``pending`` (a list) for the next lookup."""
        self._sets = [None] * len(self._sets)
        self._pending.extend(pending)

    def _flush(self) -> None:
        rows = np.array(sorted(set(self._pending)), dtype=np.int64)
        self._pending.clear()
        n = len(self._sets)
        self._table[:n, rows] = self._compute(rows, self._inputs[:n])
        # every slot's match set is rebuilt on its next lookup (measured: cheaper
        # than working out which slots the replaced rules matched, 18.1k vs 17.2k steps/s)
        self._sets = [None] * n
