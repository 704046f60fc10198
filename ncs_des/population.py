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

from dataclasses import dataclass, field

import numpy as np

#: Per-rule scalar fields other than genes, with their dtypes.  Adding a field
#: here is all it takes for it to be copied, written, and snapshotted.
SCALARS = {
    "fitness": np.float64,
    "mu": np.float64,  # self-adaptive mutation rate
    "psi": np.float64,  # self-adaptive constructivism event rate
    "omega": np.float64,  # self-adaptive node-addition rate
    "hidden": np.int64,  # connected hidden nodes
}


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


@dataclass
class RuleBatch:
    """Rules outside the population: a ``genome`` matrix plus the :data:`SCALARS`."""

    layout: GeneLayout
    genome: np.ndarray
    fitness: np.ndarray
    mu: np.ndarray
    psi: np.ndarray
    omega: np.ndarray
    hidden: np.ndarray
    parents: np.ndarray = field(default=None)  # (n, 2) parent ids, -1 = none

    def __post_init__(self):
        if self.parents is None:
            self.parents = np.full((len(self.fitness), 2), -1, dtype=np.int64)

    def __len__(self) -> int:
        return len(self.fitness)

    @property
    def genes(self) -> dict:
        return self.layout.views(self.genome)

    def select(self, idx) -> "RuleBatch":
        """A copy holding only the rules at positions ``idx``."""
        return RuleBatch(
            self.layout,
            self.genome[idx],
            parents=self.parents[idx],
            **{k: getattr(self, k)[idx] for k in SCALARS},
        )


class Population:
    """``size`` rules stored column-wise.

    ``ids`` are unique over the run (a rule keeps its id until overwritten);
    ``parents`` holds the ids each rule was copied from (-1: seeded or covered)
    and ``birth`` the step it entered the population, so lineage can be followed
    through snapshots.
    """

    def __init__(self, size: int, gene_specs: dict, hidden_max: int):
        self.size = size
        self.hidden_max = hidden_max
        self.layout = GeneLayout(gene_specs, hidden_max)
        self.genome = np.zeros((size, self.layout.size))
        self.genes = self.layout.views(self.genome)
        for name, dtype in SCALARS.items():
            setattr(self, name, np.zeros(size, dtype=dtype))
        self.ids = np.full(size, -1, dtype=np.int64)
        self.parents = np.full((size, 2), -1, dtype=np.int64)
        self.birth = np.zeros(size, dtype=np.int64)
        self.next_id = 0

    def take(self, rows) -> RuleBatch:
        """Copies of the rules at ``rows``, with their ids recorded as parents."""
        rows = np.asarray(rows, dtype=np.int64)
        parents = np.full((len(rows), 2), -1, dtype=np.int64)
        parents[:, 0] = self.ids[rows]
        return RuleBatch(
            self.layout,
            self.genome[rows],
            parents=parents,
            **{k: getattr(self, k)[rows] for k in SCALARS},
        )

    def put(self, rows, batch: RuleBatch, step: int, part=slice(None)) -> None:
        """Overwrite ``rows`` with ``batch`` (or its rules ``part``); the
        newcomers get fresh ids."""
        self.genome[rows] = batch.genome[part]
        for k in SCALARS:
            getattr(self, k)[rows] = getattr(batch, k)[part]
        self.parents[rows] = batch.parents[part]
        self.birth[rows] = step
        n = len(rows)
        self.ids[rows] = np.arange(self.next_id, self.next_id + n, dtype=np.int64)
        self.next_id += n

    def genes_of(self, rows) -> dict:
        """Named gene arrays of ``rows`` (copies)."""
        return self.layout.views(self.genome[rows])
