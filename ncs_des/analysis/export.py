"""``ncs-des export``: one snapshot's rule-base of a history as a rule-base file.

The rules are those of :func:`~.rebuild.rebuild` (the run's learner, built as
the run built it, holding the snapshot), so the file's shape facts (the
representation's gene arrays, inputs, actions, outputs, hidden_max, the
declared traits) are the scenario's own and a snapshot that does not fit the
scenario is refused.  The layout is :mod:`ncs_des.history.rulefile`'s
(docs/history.md, "Rule-base files").
"""

from __future__ import annotations

import hashlib
import os
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from ..errors import OutputError
from ..history.guarded import attribute, text_dataset
from ..history.reader import opened, plugins_used, snapshot_index, snapshots, world_kind
from ..history.rulefile import write_rule_file
from ..runs.initial import representation_of
from ..version import __version__
from .rebuild import rebuild, resolved_config

CHUNK = 1 << 20


def source_digest(path) -> str:
    """The SHA-256 of a history: of its file's bytes, or, for a partial folder,
    of each of its files' relative path and bytes in sorted order."""
    p = Path(path)
    h = hashlib.sha256()
    files = sorted(q for q in p.rglob("*") if q.is_file()) if p.is_dir() else [p]
    for q in files:
        if p.is_dir():
            h.update(str(q.relative_to(p)).encode() + b"\0")
        with open(q, "rb") as fh:
            while block := fh.read(CHUNK):
                h.update(block)
    return h.hexdigest()


def check_target(out: Path, force: bool, history) -> None:
    """Refuse, before anything is read, an ``-o`` that exists (without ``--force``),
    is the history itself, a folder, or in a missing or unwritable folder."""
    if out.is_dir():
        raise OutputError(f"{out}: is a folder, not a rule-base file; name a file with -o")
    source = Path(history)
    if out.exists() and source.exists() and os.path.samefile(out, source):
        raise OutputError(f"{out}: is the history being exported; choose another -o")
    if out.exists() and not out.is_file():
        raise OutputError(f"{out}: is not a regular file; name a rule-base file with -o")
    if out.exists() and not force:
        raise OutputError(f"{out}: exists; pass --force to replace it")
    if not out.parent.is_dir():
        raise OutputError(f"{out}: folder {str(out.parent)!r} does not exist")
    if not os.access(out.parent, os.W_OK):
        raise OutputError(f"{out}: folder {str(out.parent)!r} is not writable")


def export_rules(history, run: int, snapshot: int, out, force: bool = False) -> dict:
    """Write snapshot ``snapshot`` (negative: from the end) of run ``run`` of
    ``history`` to the rule-base file ``out``; returns its root facts (with
    ``path``).  Errors are one line naming the file and what is missing."""
    out = Path(out)
    check_target(out, force, history)
    with opened(history) as f:
        snaps = snapshots(f, run)
        k = snapshot_index(snaps, snapshot, run, history)
        scenario = text_dataset(f, "scenario") or ""
        resolved = text_dataset(f, "scenario_resolved") or ""
        plugins = plugins_used(f)
        kind = world_kind(f)
        source_version = attribute(f, "ncs_des_version", str, "")
    _world, learner, trial = rebuild(history, run, k)
    pop = learner.pop
    stages = plugins.get("stages", {}) if isinstance(plugins, dict) else {}
    rep = stages.get("representation") if isinstance(stages, dict) else None
    if isinstance(rep, dict) and rep.get("package") and rep.get("plugin"):
        representation = f"{rep['package']}:{rep['plugin']}"
    else:  # a history before the plugins attribute: the scenario's own choice, looked up here
        representation = representation_of(resolved_config(history))
    facts = {
        "ncs_des_version": __version__,
        "created": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "rules": pop.size,
        "representation": representation,
        "n_inputs": learner.n_inputs,
        "n_actions": learner.n_actions,
        "n_outputs": learner.n_outputs,
        "hidden_max": pop.hidden_max,
        "genes": {name: list(spec.shape) for name, spec in pop.layout.specs.items()},
        "traits": list(pop.declared),
        "world_kind": kind,
        "plugins": plugins,
        "source_history": str(Path(history).resolve()),
        "source_sha256": source_digest(history),
        "source_run": int(run),
        "source_snapshot": k,
        "source_trial": trial,
        "source_step": int(snaps["step"][k]),
        "source_ncs_des_version": source_version,
    }
    arrays = {name: np.array(value) for name, value in pop.state().items()}
    write_rule_file(out, arrays, facts, scenario, resolved)
    return {**facts, "path": out}
