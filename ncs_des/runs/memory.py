"""Whether a run fits in memory: an estimate made at validation, before anything is allocated.

A replicate's large arrays are its rule-base (the genome, traits and the
copies seeding, the GA and a snapshot make of it), the forward pass's
temporaries, the match cache (``capacity x population`` answers) and the
buffered per-trial hidden-node counts.  :func:`estimate` adds them up from
the gene layout the selected representation declares; :func:`check_memory`
refuses a scenario whose replicates, as many at once as run in parallel,
would not fit in the memory available (RAM, a cgroup limit, an address-space
limit), in one line naming the key that dominates.  The estimate errs high
(every cache slot filled, two extra copies of the genome); a run that fits
it fits.
"""

from __future__ import annotations

import math
import resource
from pathlib import Path

from ..errors import ScenarioError
from ..plugins.manager import build_manager, stage_callers
from ..plugins.registry import select

#: bytes per stored number (float64 / int64)
WORD = 8
#: copies of the genome a replicate may hold at once (population, seeding or GA temporaries, snapshot)
GENOME_COPIES = 4
#: per-rule traits and bookkeeping: fitness, mu, psi, omega, hidden, ids, two parents, birth
TRAITS = 9
#: the interpreter, numpy, pymunk and the kernel, before any rule exists
BASE_BYTES = 100 << 20


def estimate(cfg, n_inputs: int, n_actions: int, default_cache: int = 0) -> dict[str, int]:
    """Bytes one replicate of ``cfg`` needs for its ``rule-base`` (with the
    forward pass), its ``match cache`` (``default_cache``: the world's, when
    the scenario sets none) and its buffered ``hidden-node counts``."""
    learner = cfg.learner
    stage = stage_callers(build_manager(select(cfg)))
    n_outputs = stage["ncs_n_outputs"](params=learner, n_actions=n_actions)
    specs = stage["ncs_gene_specs"](params=learner, n_inputs=n_inputs, n_outputs=n_outputs)
    genes = sum(math.prod(spec.shape) for spec in specs.values())
    P, H = learner.population, learner.hidden_max
    cache = learner.match_cache if learner.match_cache is not None else default_cache
    return {
        "rule-base": WORD * P * (GENOME_COPIES * genes + TRAITS + 4 * H + n_outputs),
        "match cache": WORD * cache * (P + n_inputs),
        "hidden-node counts": WORD * (H + 1) * cfg.record.flush_every,
    }


def _cause(cfg, part: str) -> str:
    """The key to blame for ``part``: the rule-base's is whichever of its size
    keys stands further above its default."""
    if part == "match cache":
        return "learner.match_cache"
    if part == "hidden-node counts":
        return "learner.hidden_max"
    defaults = type(cfg.learner).model_fields
    by_rules = cfg.learner.population / defaults["population"].default
    by_nodes = cfg.learner.hidden_max / defaults["hidden_max"].default
    return "learner.population" if by_rules >= by_nodes else "learner.hidden_max"


def available() -> int | None:
    """Bytes this process may still allocate: the least of the RAM available,
    the cgroup's limit less its use, and the address-space limit (None: unknown)."""
    found = []
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                found.append(int(line.split()[1]) * 1024)
    except (OSError, ValueError, IndexError):
        pass
    try:
        limit = Path("/sys/fs/cgroup/memory.max").read_text().strip()
        if limit != "max":
            found.append(int(limit) - int(Path("/sys/fs/cgroup/memory.current").read_text()))
    except (OSError, ValueError):
        pass
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft != resource.RLIM_INFINITY:
        found.append(soft)
    return min(found) if found else None


def gigabytes(n: int) -> str:
    return f"{n / (1 << 30):,.1f} GiB"


def check_memory(cfg, world, parallel: int = 1, free: int | None = None) -> int:
    """The estimated bytes of ``parallel`` replicates of ``cfg`` in ``world``
    at once; a :class:`ScenarioError` naming the dominant key if they exceed
    ``free`` (default :func:`available`)."""
    parts = estimate(cfg, world.n_inputs, world.n_actions, world.default_cache)
    total = parallel * (BASE_BYTES + sum(parts.values()))
    free = available() if free is None else free
    if free is not None and total > free:
        part = max(parts, key=parts.get)
        key = _cause(cfg, part)
        value = getattr(cfg.learner, key.removeprefix("learner."))
        at_once = f"{parallel} replicates at once need" if parallel > 1 else "a run needs"
        raise ScenarioError(
            f"{key}: with {value:,}, {at_once} about {gigabytes(total)} of memory "
            f"(the {part}: {gigabytes(parallel * parts[part])}), more than the {gigabytes(free)} available"
        )
    return total


__all__ = ["available", "check_memory", "estimate"]
