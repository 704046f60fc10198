"""The rule-base as a struct of arrays.

Every per-rule quantity is one numpy array with the rule index first, so a
stage touches the whole rule-base with a handful of vector operations instead
of a Python loop over rules.  A rule's genes (all its weights, centres,
spreads...) are one row of a ``genome`` matrix; a representation names parts
of that row (:class:`GeneSpec`) and sees them as reshaped views
(``pop.genes["w_hidden"]``).  One matrix keeps copying, mutation and clipping
of offspring at one numpy call each, whatever the representation.

Hidden-node genes are padded to ``hidden_max``; ``hidden[i]`` says how many of
rule ``i``'s hidden nodes are connected (nodes ``0 .. hidden[i]-1``), so
variable-size networks share one fixed layout.  Rules not (yet) in the
population -- offspring, covering candidates -- travel as a :class:`RuleBatch`
with the same fields and a leading rule axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Per-rule real values, stored as the rows of one ``traits`` array ``(4, n)``
#: so that copying, writing and averaging them is one numpy call; each is
#: also an attribute (a view of its row): ``pop.fitness``, ``batch.mu``...
TRAITS = ("fitness", "mu", "psi", "omega")  # fitness; self-adaptive mutation, constructivism, node-addition rates
#: Per-rule fields a snapshot stores besides the genome (``hidden``: connected hidden nodes).
SCALARS = TRAITS + ("hidden",)
#: Per-rule lineage: the rule's id, the ids it was copied from (-1: none), the step it was born
LINEAGE = ("ids", "parents", "birth")
#: names a plugin's declared trait (``ncs_rule_traits``) may not take
RESERVED = SCALARS + LINEAGE + ("genes", "traits")
#: a trait's row in ``traits``, for the four every rule has
TRAIT_INDEX = {name: i for i, name in enumerate(TRAITS)}


@dataclass(frozen=True)
class GeneSpec:
    """One named part of a rule's genome.

    ``hidden_axis``: the axis (not counting the rule axis) indexed by hidden
    node, or ``None``; on that axis, indices ``>= hidden_max`` (an output bias)
    are always connected.  ``init``: uniform seeding range.  ``bounds``: values
    are clipped to it after mutation (``None``: unbounded).
    """

    shape: tuple
    hidden_axis: int | None
    init: tuple
    bounds: tuple | None = None


class GeneLayout:
    """Where each :class:`GeneSpec` lives in the genome row, and the per-column
    facts mutation and constructivism need (seeding range, bounds, which
    hidden node a column belongs to)."""

    def __init__(self, specs: dict, hidden_max: int):
        self.specs = dict(specs)
        self.hidden_max = hidden_max
        self.slices = {}
        cols = []
        start = 0
        for name, spec in self.specs.items():
            n = int(np.prod(spec.shape))
            self.slices[name] = slice(start, start + n)
            cols.append((spec, n))
            start += n
        self.size = start
        self.init_low = np.concatenate([np.full(n, float(s.init[0])) for s, n in cols])
        self.init_high = np.concatenate([np.full(n, float(s.init[1])) for s, n in cols])
        lo = [np.full(n, -np.inf if s.bounds is None else float(s.bounds[0])) for s, n in cols]
        hi = [np.full(n, np.inf if s.bounds is None else float(s.bounds[1])) for s, n in cols]
        self.low, self.high = np.concatenate(lo), np.concatenate(hi)
        self.bounded = bool(np.isfinite(self.low).any() or np.isfinite(self.high).any())
        #: (low, high) when every column shares them: a scalar clip is cheaper
        self.common_bounds = (
            (float(self.low[0]), float(self.high[0]))
            if self.size and (self.low == self.low[0]).all() and (self.high == self.high[0]).all()
            else None
        )
        # node[c]: the hidden node column c belongs to, or -1 (always connected)
        node = []
        for spec, n in cols:
            if spec.hidden_axis is None:
                node.append(np.full(n, -1))
                continue
            idx = np.indices(spec.shape)[spec.hidden_axis].ravel()
            node.append(np.where(idx < hidden_max, idx, -1))
        self.node = np.concatenate(node)
        #: connected[h]: bool mask of the columns live in a rule with h hidden nodes
        self.connected = np.array([(self.node < h) for h in range(hidden_max + 1)])

    def views(self, genome: np.ndarray) -> dict:
        """Named views (no copies) of a ``(n, size)`` genome matrix."""
        n = genome.shape[0]
        return {k: genome[:, s].reshape(n, *self.specs[k].shape) for k, s in self.slices.items()}

    def node_columns(self, j: int) -> np.ndarray:
        """Genome columns of hidden node ``j`` (its input and output weights)."""
        return np.flatnonzero(self.node == j)

    def random(self, n: int, rng) -> np.ndarray:
        """``(n, size)`` genomes, uniform in each column's seeding range."""
        return rng.uniform(self.init_low, self.init_high, size=(n, self.size))


class RuleBatch:
    """Rules outside the population: a ``genome`` matrix, the ``traits``
    ``(4 + declared, n)`` (also as views ``fitness``, ``mu``, ``psi``,
    ``omega``, and :meth:`trait` for any by name), the connected ``hidden``
    counts and ``parents`` ids ``(n, 2)`` (-1: none).  ``index``: each
    trait's row (the population's; default the four every rule has)."""

    def __init__(self, layout: GeneLayout, genome, traits, hidden, parents=None, index=None):
        self.layout = layout
        self.genome = genome
        self.traits = traits
        self.fitness, self.mu, self.psi, self.omega = traits[:4]
        self.hidden = hidden
        self.parents = parents if parents is not None else np.full((len(hidden), 2), -1, dtype=np.int64)
        self.index = TRAIT_INDEX if index is None else index

    def __len__(self) -> int:
        return len(self.hidden)

    @property
    def genes(self) -> dict:
        return self.layout.views(self.genome)

    def trait(self, name: str) -> np.ndarray:
        """The row of trait ``name`` (a view: writing it changes the batch)."""
        return self.traits[self.index[name]]

    def select(self, idx) -> RuleBatch:
        """A copy holding only the rules at positions ``idx``."""
        return RuleBatch(self.layout, self.genome[idx], self.traits[:, idx], self.hidden[idx], self.parents[idx],
                         self.index)


class Population:
    """``size`` rules stored column-wise.

    ``ids`` are unique over the run (a rule keeps its id until overwritten);
    ``parents`` holds the ids each rule was copied from (-1: seeded or covered)
    and ``birth`` the step it entered the population, so lineage can be followed
    through snapshots.
    """

    def __init__(self, size: int, gene_specs: dict, hidden_max: int, declared: dict | None = None):
        self.size = size
        self.hidden_max = hidden_max
        self.layout = GeneLayout(gene_specs, hidden_max)
        self.genome = np.zeros((size, self.layout.size))
        self.genes = self.layout.views(self.genome)
        #: the plugins' declared traits (``ncs_rule_traits``): name -> a fresh rule's value, rows 4.. of ``traits``
        self.declared = dict(declared or {})
        self.index = {**TRAIT_INDEX, **{name: len(TRAITS) + i for i, name in enumerate(self.declared)}}
        self.traits = np.zeros((len(self.index), size))
        self.fitness, self.mu, self.psi, self.omega = self.traits[:4]  # row views: never rebind them
        self.hidden = np.zeros(size, dtype=np.int64)
        self.ids = np.full(size, -1, dtype=np.int64)
        self.parents = np.full((size, 2), -1, dtype=np.int64)
        self.birth = np.zeros(size, dtype=np.int64)
        self.next_id = 0

    def take(self, rows) -> RuleBatch:
        """Copies of the rules at ``rows``, with their ids recorded as parents."""
        rows = np.asarray(rows, dtype=np.int64)
        parents = np.full((len(rows), 2), -1, dtype=np.int64)
        parents[:, 0] = self.ids[rows]
        return RuleBatch(self.layout, self.genome[rows], self.traits[:, rows], self.hidden[rows], parents, self.index)

    def trait(self, name: str) -> np.ndarray:
        """The row of trait ``name`` (``fitness`` ... or a declared one): a view, written in place."""
        return self.traits[self.index[name]]

    def put(self, rows, batch: RuleBatch, step: int) -> None:
        """Overwrite ``rows`` with ``batch``; the newcomers get fresh ids.
        Where a row repeats, the later rule wins (numpy assignment order), as
        if they had been written one after the other."""
        self.genome[rows] = batch.genome
        self.traits[:, rows] = batch.traits
        self.hidden[rows] = batch.hidden
        self.parents[rows] = batch.parents
        self.birth[rows] = step
        n = len(rows)
        self.ids[rows] = np.arange(self.next_id, self.next_id + n, dtype=np.int64)
        self.next_id += n

    def genes_of(self, rows) -> dict:
        """Named gene arrays of ``rows`` (copies)."""
        return self.layout.views(self.genome[rows])

    def state(self) -> dict:
        """Every per-rule array by its snapshot name (``fitness`` ... ``birth``,
        ``genes/<name>``, ``traits/<name>`` of the declared traits): views, not
        copies.  :meth:`load` takes the same."""
        out = {k: getattr(self, k) for k in SCALARS + LINEAGE}
        out.update({f"genes/{k}": v for k, v in self.genes.items()})
        out.update({f"traits/{k}": self.trait(k) for k in self.declared})
        return out

    def load(self, state: dict) -> None:
        """Overwrite the whole rule-base with ``state`` (as :meth:`state` gives,
        e.g. one snapshot of a history); later rules get ids after the largest."""
        for key, view in self.state().items():
            if key not in state:
                raise KeyError(key)
            view[...] = state[key]
        self.next_id = int(self.ids.max()) + 1 if self.size else 0
