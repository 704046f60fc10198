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
it fits.  Packing the history at the end adds no more than its buffers
(:data:`~ncs_des.history.assemble.SNAPSHOT_BUFFER` and ``ROWS_BUFFER``):
it streams, whatever the number of snapshots.

The history's size on disk is estimated too (:func:`disk_estimate`), from the
record options: the snapshots (``record.snapshot_every``, exact: a rule-base
each), the per-trial rows (exact), the birth log (``record.births``:
:data:`BIRTHS_PER_TRIAL` a trial, high for a long run), the
trajectories and action logs (``record.trajectory_every`` /
``record.actions_every``: ``run.max_steps_per_trial`` rows each, high), as the
partial folder holds them (uncompressed; ``OUT.h5`` is compressed, and is
written beside the folder before it is removed).  :func:`check_disk`
refuses a scenario whose snapshots and rows alone -- what the partial folder
surely holds -- exceed the free space of the output's folder.
"""

from __future__ import annotations

import math
import resource
import shutil
from pathlib import Path

from ..errors import ScenarioError
from ..learner.births import BIRTH_DTYPE
from ..plugins.calling import Stages
from ..plugins.manager import build_manager
from ..plugins.registry import select

#: bytes per stored number (float64 / int64)
WORD = 8
#: copies of the genome a replicate may hold at once (population, seeding or GA temporaries, snapshot)
GENOME_COPIES = 4
#: per-rule traits and bookkeeping: fitness, mu, psi, omega, hidden, ids, two parents, birth
TRAITS = 9
#: the interpreter, numpy, pymunk and the kernel, before any rule exists
BASE_BYTES = 100 << 20
#: per rule of a snapshot besides its genes: fitness, mu, psi, omega, hidden, ids, two parents, birth
SNAPSHOT_TRAITS = 9
#: numbers of a trial's row besides its hidden-node counts (the robot arena's has the most)
TRIAL_COLUMNS = 22
#: births a trial logs (Woods1: 2,972 in its first 400 trials with 1,000 rules; far fewer once it has learnt: high)
BIRTHS_PER_TRIAL = 8
#: numbers of a row of a trajectory / an action log (schema: (n, 4) and (n, 8))
TRAJECTORY_COLUMNS, ACTION_LOG_COLUMNS = 4, 8
#: bytes of a snapshot file / a segment file besides its numbers (the .npz's headers: about 250 a member)
SNAPSHOT_FILE_BYTES, SEGMENT_FILE_BYTES = 3 << 10, 6 << 10


def estimate(cfg, n_inputs: int, n_actions: int, default_cache: int = 0) -> dict[str, int]:
    """Bytes one replicate of ``cfg`` needs for its ``rule-base`` (with the
    forward pass), its ``match cache`` (``default_cache``: the world's, when
    the scenario sets none) and its buffered ``hidden-node counts``."""
    learner = cfg.learner
    genes, n_outputs = _genes(cfg, n_inputs, n_actions)
    P, H = learner.population, learner.hidden_max
    cache = learner.match_cache if learner.match_cache is not None else default_cache
    return {
        "rule-base": WORD * P * (GENOME_COPIES * genes + TRAITS + 4 * H + n_outputs),
        "match cache": WORD * cache * (P + n_inputs),
        "hidden-node counts": WORD * (H + 1) * cfg.record.flush_every,
    }


def _genes(cfg, n_inputs: int, n_actions: int) -> tuple[int, int]:
    """``(numbers of one rule's genes, outputs)`` of the selected representation."""
    stages = Stages(build_manager(select(cfg)))
    n_outputs = stages.n_outputs(params=cfg.learner, n_actions=n_actions)
    specs = stages.gene_specs(params=cfg.learner, n_inputs=n_inputs, n_outputs=n_outputs)
    return sum(math.prod(spec.shape) for spec in specs.values()), n_outputs


def _logged(every: int, trials: int) -> int:
    """How many trials of ``trials`` log a record kept every ``every`` trials and the last (0: none)."""
    return 0 if not every else -(-trials // every) + (1 if (trials - 1) % every else 0)


def disk_estimate(cfg, n_inputs: int, n_actions: int) -> dict[str, int]:
    """Bytes of the history of every run of ``cfg``, by record, as the partial folder holds them:
    ``snapshots``, ``trial rows``, ``births``, ``trajectories``, ``action logs`` (see the module)."""
    rec, run, learner = cfg.record, cfg.run, cfg.learner
    genes, _ = _genes(cfg, n_inputs, n_actions)
    P, T = learner.population, run.trials
    snapshots = (T // rec.snapshot_every if rec.snapshot_every else 0) + (
        1 if rec.snapshot_final and not (rec.snapshot_every and T % rec.snapshot_every == 0) else 0
    )
    actions = _logged(rec.actions_every, T)
    trajectories = max(actions, _logged(rec.trajectory_every, T))
    rows = run.max_steps_per_trial
    segments = -(-T // rec.flush_every) + (T // rec.snapshot_every if rec.snapshot_every else 0)  # a flush per snapshot
    per_run = {
        "snapshots": snapshots * (WORD * P * (genes + SNAPSHOT_TRAITS) + SNAPSHOT_FILE_BYTES),
        "trial rows": T * WORD * (TRIAL_COLUMNS + learner.hidden_max + 1) + segments * SEGMENT_FILE_BYTES,
        "births": (P + BIRTHS_PER_TRIAL * T) * BIRTH_DTYPE.itemsize if rec.births else 0,
        "trajectories": trajectories * rows * WORD * TRAJECTORY_COLUMNS,
        "action logs": actions * rows * WORD * ACTION_LOG_COLUMNS,
    }
    return {part: run.runs * n for part, n in per_run.items()}


#: the key each record of :func:`disk_estimate` grows with
DISK_KEYS = {
    "snapshots": "record.snapshot_every", "trial rows": "run.trials", "births": "record.births",
    "trajectories": "record.trajectory_every", "action logs": "record.actions_every",
}  # fmt: skip
#: the records the partial folder surely holds as estimated (the others' sizes are guesses)
SURE = ("snapshots", "trial rows")


def free_disk(folder) -> int | None:
    """Bytes free on the disk of ``folder`` (or of its nearest existing parent; None: unknown)."""
    folder = Path(folder).absolute()
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    try:
        return shutil.disk_usage(folder).free
    except OSError:
        return None


def describe_disk(parts: dict[str, int], free: int | None, folder) -> str:
    """``history about 1.2 GiB on disk (snapshots 1.1 GiB, ...), 50.3 GiB free in FOLDER``."""
    shown = ", ".join(f"{part} {size(n)}" for part, n in parts.items() if n)
    where = f", {size(free)} free in {folder}" if free is not None else ""
    return f"history about {size(sum(parts.values()))} on disk ({shown}){where}"


def check_disk(cfg, world, folder, free: int | None = None) -> tuple[dict[str, int], int | None]:
    """``(disk_estimate, free bytes)`` for a history written in ``folder``; a :class:`ScenarioError`
    naming the key of the largest sure record if the sure records (:data:`SURE`) exceed ``free``
    (default: :func:`free_disk` of ``folder``)."""
    parts = disk_estimate(cfg, world.n_inputs, world.n_actions)
    free = free_disk(folder) if free is None else free
    sure = sum(parts[p] for p in SURE)
    if free is not None and sure > free:
        part = max(SURE, key=parts.get)  # type: ignore[arg-type]  # (every part is in parts: never None)
        key = DISK_KEYS[part]
        section, _, name = key.partition(".")
        value = getattr(getattr(cfg, section), name)
        raise ScenarioError(
            f"{key}: with {value:,}, the history needs at least {size(sure)} on disk "
            f"(the {part}: {size(parts[part])}), more than the {size(free)} free in {folder}"
        )
    return parts, free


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


def size(n: int) -> str:
    """``n`` bytes in GiB, MiB or KiB, whichever shows it best (``1.2 GiB``, ``35.0 MiB``, ``4.0 KiB``)."""
    for unit, shift in (("GiB", 30), ("MiB", 20)):
        if n >= 1 << shift:
            return f"{n / (1 << shift):,.1f} {unit}"
    return f"{n / 1024:,.1f} KiB"


def check_memory(cfg, world, parallel: int = 1, free: int | None = None) -> int:
    """The estimated bytes of ``parallel`` replicates of ``cfg`` in ``world``
    at once; a :class:`ScenarioError` naming the dominant key if they exceed
    ``free`` (default :func:`available`)."""
    parts = estimate(cfg, world.n_inputs, world.n_actions, world.default_cache)
    total = parallel * (BASE_BYTES + sum(parts.values()))
    free = available() if free is None else free
    if free is not None and total > free:
        part = max(parts, key=parts.get)  # type: ignore[arg-type]  # (a key of parts: never None)
        key = _cause(cfg, part)
        value = getattr(cfg.learner, key.removeprefix("learner."))
        at_once = f"{parallel} replicates at once need" if parallel > 1 else "a run needs"
        raise ScenarioError(
            f"{key}: with {value:,}, {at_once} about {gigabytes(total)} of memory "
            f"(the {part}: {gigabytes(parallel * parts[part])}), more than the {gigabytes(free)} available"
        )
    return total


__all__ = ["available", "check_disk", "check_memory", "describe_disk", "disk_estimate", "estimate", "free_disk"]
