"""A run's initial rule-base from a rule-base file (``[learner] init_from``).

:func:`init_from_path` resolves the file against the scenario's folder (as a
maze's map is); :func:`start_from_file` reads it (:mod:`ncs_des.history.rulefile`,
as data only), checks it against the learner the scenario built and puts its
rules in place.  Each difference from the scenario is one line naming the
file, the key, the file's value and the scenario's; all of them are raised
together as one :class:`~ncs_des.errors.ScenarioError`.

The population size (the named behaviour "fittest first, seeded to fill",
docs/parameters.md): a file of more rules than ``learner.population`` gives
its fittest ``population`` rules (ties: the earlier row), in the file's order;
a file of fewer gives all its rules, in rows ``0 .. k-1``, and the rows after
keep the rules the learner seeded.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import HistoryError, ScenarioError
from ..plugins.registry import select

if TYPE_CHECKING:
    from ..history.rulefile import RuleFile

KEY = "learner.init_from"


def init_from_path(loaded) -> Path | None:
    """The rule-base file a run starts from, resolved against the scenario's
    folder; None without ``init_from`` or for a reader (``base_dir`` None:
    no path a history names is read)."""
    name = loaded.config.learner.init_from
    if name is None or loaded.base_dir is None:
        return None
    return Path(loaded.base_dir) / name


def representation_of(cfg) -> str:
    """The scenario's representation plugin as ``PACKAGE:NAME``."""
    spec = select(cfg).stages["representation"].spec
    return f"{spec.dist}:{spec.name}"


def differences(rules: RuleFile, learner, representation: str) -> list[str]:
    """One line per way ``rules`` does not fit ``learner`` (built from the
    scenario whose representation is ``representation``): the file, the key,
    the file's value and the scenario's."""
    pop = learner.pop
    facts = rules.facts
    ours = {
        "representation": representation,
        "n_inputs": learner.n_inputs,
        "n_actions": learner.n_actions,
        "n_outputs": learner.n_outputs,
        "hidden_max": pop.hidden_max,
    }
    lines = [f"{rules.path}: {key}: the file's {facts[key]!r}, the scenario's {value!r}"
             for key, value in ours.items() if facts[key] != value]  # fmt: skip
    theirs = facts["genes"]
    for name in sorted(set(theirs) | set(pop.layout.specs)):
        mine = tuple(pop.layout.specs[name].shape) if name in pop.layout.specs else None
        if theirs.get(name) != mine:
            shown = ["absent" if s is None else str(tuple(s)) for s in (theirs.get(name), mine)]
            lines.append(f"{rules.path}: genes.{name}: the file's {shown[0]}, the scenario's {shown[1]}")
    if sorted(facts["traits"]) != sorted(pop.declared):
        lines.append(f"{rules.path}: traits: the file's {sorted(facts['traits'])}, the scenario's "
                     f"{sorted(pop.declared)} (the plugins' declared per-rule traits)")  # fmt: skip
    return lines


def chosen_rows(fitness: np.ndarray, population: int) -> np.ndarray:
    """The rows of a file's rules a run of ``population`` rules starts from
    ("fittest first, seeded to fill"): all of them if they fit, else the
    ``population`` fittest (ties: the earlier row), in the file's order."""
    if len(fitness) <= population:
        return np.arange(len(fitness))
    return np.sort(np.argsort(-fitness, kind="stable")[:population])


def _read(loaded, path: Path) -> RuleFile:
    """The rule-base file at ``path``, read as data; a :class:`ScenarioError` naming the scenario and the key."""
    from ..history.rulefile import read_rule_file  # lazy: h5py only for a run that starts from a file

    try:
        return read_rule_file(path)
    except HistoryError as exc:
        raise ScenarioError(f"{loaded.path}: {KEY}: {exc}") from None


def start_from_file(loaded, learner) -> RuleFile | None:
    """Put the rules of the scenario's ``init_from`` file in ``learner`` (just
    built); None without one.  A file that cannot be read or does not fit is a
    :class:`ScenarioError` naming the scenario and the key."""
    path = init_from_path(loaded)
    if path is None:
        return None
    rules = _read(loaded, path)
    lines = differences(rules, learner, representation_of(loaded.config))
    if lines:
        raise ScenarioError("\n".join(f"{loaded.path}: {KEY}: {line}" for line in lines))
    rows = chosen_rows(rules.arrays["fitness"], learner.pop.size)
    learner.start_from({name: value[rows] for name, value in rules.arrays.items()})
    return rules


#: what a history's root attribute ``init_from`` copies of the rule-base file's own root attributes
PROVENANCE = ("representation", "rules", "source_history", "source_sha256", "source_run", "source_snapshot",
              "source_trial", "source_step", "created")


def init_from_attrs(loaded) -> dict:
    """The history's root attribute of a run started from a rule-base file:
    ``{"init_from": JSON text}`` of the file's path and SHA-256 and its
    :data:`PROVENANCE`; ``{}`` without ``init_from``."""
    path = init_from_path(loaded)
    if path is None:
        return {}
    rules = _read(loaded, path)
    record = {"path": str(path), "sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
              **{key: rules.facts[key] for key in PROVENANCE}}
    return {"init_from": json.dumps(record, sort_keys=True)}
