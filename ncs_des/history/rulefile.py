"""The rule-base file: one population carried out of a history, to start another run from.

``ncs-des export`` writes it (:func:`write_rule_file`); ``[learner] init_from``
reads it (:func:`read_rule_file`).  The layout (docs/history.md, "Rule-base
files")::

    /                 attrs: format = "ncs-des rule-base", format_version = 1, ncs_des_version, created,
                             rules, representation, n_inputs, n_actions, n_outputs, hidden_max,
                             genes (JSON: name -> shape of one rule's array), traits (JSON: declared names),
                             world_kind, plugins (JSON), source_history, source_sha256, source_run,
                             source_snapshot, source_trial, source_step, source_ncs_des_version
    /scenario         the text of the scenario the rules were learned in
    /scenario_resolved   that scenario validated, as JSON
    /rules/<name>     fitness, mu, psi, omega (rules,) float64; hidden (rules,) int64;
                      ids, birth (rules,) int64 and parents (rules, 2) int64: the source run's lineage
    /rules/genes/<name>    (rules, ...) float64: the representation's arrays
    /rules/traits/<name>   (rules,) float64: the plugins' declared per-rule values

A file is parsed as data only: attributes by type (JSON text for the dicts),
datasets by dtype and shape before a byte of their data is read (so a huge
declared shape is refused, not allocated), then for finiteness and range.
Every problem is one :class:`~ncs_des.errors.HistoryError` line naming the
file and the attribute or dataset.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from ..errors import HistoryError
from ..rulebase import LINEAGE, SCALARS, TRAITS
from .assemble import H5_ERRORS, library_message
from .atomic import replacing
from .guarded import attribute, member, members, read_dataset, text_dataset
from .schema import STRING

FORMAT = "ncs-des rule-base"
FORMAT_VERSION = 1
#: the group of the per-rule arrays
RULES = "rules"
#: the most rules a file may hold, and the most values one of its arrays may hold (refused before reading)
MAX_RULES = 10_000_000
MAX_VALUES = 200_000_000
#: the whole numbers every file states about its rules' shape, each at least 1
SHAPE_FACTS = ("rules", "n_inputs", "n_actions", "n_outputs", "hidden_max")
#: the per-rule arrays every file has besides genes and traits: name -> (dtype kind, trailing shape)
FIXED = {**{name: ("f", ()) for name in TRAITS}, "hidden": ("i", ()), "ids": ("i", ()), "parents": ("i", (2,)),
         "birth": ("i", ())}
assert set(FIXED) == set(SCALARS + LINEAGE)
DESCRIPTIONS = {
    "fitness": "each rule's fitness",
    "mu": "each rule's self-adaptive mutation rate mu",
    "psi": "each rule's self-adaptive constructivism rate psi",
    "omega": "each rule's self-adaptive node-addition rate omega",
    "hidden": "each rule's connected hidden nodes",
    "ids": "each rule's id in the source run",
    "parents": "the source run's ids of the rules each rule was copied from, -1 for none: (rules, 2)",
    "birth": "the decision (step) of the source run at which each rule was written",
}


@dataclass(frozen=True)
class RuleFile:
    """A rule-base file, read and checked.  ``facts``: the root attributes
    (the shape facts as ints, ``genes`` as name -> shape tuple, ``traits`` a
    list, the rest as stored); ``arrays``: every per-rule array by its
    snapshot name (``fitness`` ... ``birth``, ``genes/<name>``,
    ``traits/<name>``), float64 or int64, the rule axis first."""

    path: Path
    facts: dict
    arrays: dict
    scenario: str
    scenario_resolved: str

    @property
    def size(self) -> int:
        return int(self.facts["rules"])


def write_rule_file(path, arrays: dict, facts: dict, scenario: str, scenario_resolved: str) -> Path:
    """Write a rule-base file at ``path``, whole or not at all (a temporary
    file renamed into place).  ``arrays``: per-rule arrays by snapshot name
    (as :meth:`~ncs_des.rulebase.Population.state` gives); ``facts``: the root
    attributes besides ``format`` and ``format_version`` (dicts and lists are
    stored as JSON text)."""
    path = Path(path)
    with replacing(path) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["format"] = FORMAT
        f.attrs["format_version"] = FORMAT_VERSION
        for key, value in facts.items():
            f.attrs[key] = json.dumps(value, sort_keys=True) if isinstance(value, (dict, list, tuple)) else value
        f.create_dataset("scenario", data=scenario, dtype=STRING)
        f.create_dataset("scenario_resolved", data=scenario_resolved, dtype=STRING)
        group = f.create_group(RULES)
        for name, value in arrays.items():
            kind = FIXED.get(name, ("f",))[0]
            data = np.asarray(value, dtype=np.float64 if kind == "f" else np.int64)
            ds = group.create_dataset(name, data=data)
            ds.attrs["description"] = DESCRIPTIONS.get(name, f"the rules' {name.replace('/', ' ')}")
    return path


def _fail(path, what: str):
    raise HistoryError(f"{path}: {what}")


def _json(f, path, name: str, kind: type):
    text = attribute(f, name, str)
    if text is None:
        _fail(path, f"no root attribute {name} (a rule-base file has one)")
    try:
        value = json.loads(text)
    except (ValueError, RecursionError):
        value = None
    if not isinstance(value, kind):
        _fail(path, f"root attribute {name} is not JSON text of a {kind.__name__}")
    return value


def _facts(f, path) -> dict:
    """The root attributes, type and range checked."""
    if attribute(f, "format", str) != FORMAT:
        _fail(path, f"not an ncs-des rule-base file (root attribute 'format' is not {FORMAT!r})")
    version = attribute(f, "format_version", int)
    if version != FORMAT_VERSION:
        _fail(path, f"rule-base format_version {version} is not one this reader knows ({FORMAT_VERSION})")
    facts: dict = {}
    for name in SHAPE_FACTS:
        value = attribute(f, name, int)
        top = MAX_RULES if name == "rules" else MAX_VALUES
        if value is None or not 1 <= value <= top:
            _fail(path, f"root attribute {name} is {value!r}, expected a whole number from 1 to {top}")
        facts[name] = value
    representation = attribute(f, "representation", str)
    if not representation:
        _fail(path, "root attribute representation is missing or empty, expected the plugin's PACKAGE:NAME")
    facts["representation"] = representation
    genes = _json(f, path, "genes", dict)
    facts["genes"] = {}
    for name, shape in genes.items():
        if not name.isidentifier() or not isinstance(shape, list) or len(shape) > 8 or not all(
                type(n) is int and 1 <= n <= MAX_VALUES for n in shape):
            _fail(path, f"root attribute genes: {name!r}: expected an identifier and a shape of whole numbers >= 1")
        facts["genes"][name] = tuple(shape)
    if not facts["genes"]:
        _fail(path, "root attribute genes names no gene array")
    traits = _json(f, path, "traits", list)
    if not all(isinstance(t, str) and t.isidentifier() and t not in FIXED for t in traits) or len(set(traits)) != len(
            traits):
        _fail(path, "root attribute traits: expected a list of distinct identifiers (the declared trait names)")
    facts["traits"] = list(traits)
    for name, kind in (("plugins", dict),):
        facts[name] = _json(f, path, name, kind) if name in f.attrs else {}
    for name in ("world_kind", "created", "ncs_des_version", "source_history", "source_sha256",
                 "source_ncs_des_version"):
        facts[name] = attribute(f, name, str, "")
    for name in ("source_run", "source_snapshot", "source_trial", "source_step"):
        facts[name] = attribute(f, name, int, -1)
    return facts


def _array(group, path, name: str, kind: str, shape: tuple) -> np.ndarray:
    """``/rules/<name>``: checked to be a dataset of ``kind`` (``f`` float, ``i`` whole numbers) and ``shape``
    before its data is read, then read as float64 / int64 and checked finite."""
    ds = member(group, name, h5py.Dataset)
    where = f"/{RULES}/{name}"
    if ds is None:
        _fail(path, f"no dataset {where} (a rule-base file has one)")
    dtype, found = ds.dtype, ds.shape
    if found != shape:
        _fail(path, f"{where} has shape {found}, expected {shape}")
    if kind == "f" and dtype.kind != "f":
        _fail(path, f"{where} holds values of type {dtype}, expected floating-point numbers")
    if kind == "i" and (dtype.kind not in "iu" or dtype.itemsize > 8):
        _fail(path, f"{where} holds values of type {dtype}, expected whole numbers (integers)")
    if int(np.prod(shape, dtype=np.float64)) > MAX_VALUES:
        _fail(path, f"{where} has {np.prod(shape, dtype=np.float64):.0f} values, more than {MAX_VALUES}")
    data = read_dataset(ds)
    if kind == "f":
        data = np.asarray(data, dtype=np.float64)
        if not np.isfinite(data).all():
            _fail(path, f"{where} holds a NaN or infinite value, expected finite numbers")
    else:
        if dtype.kind == "u" and data.size and int(data.max()) > np.iinfo(np.int64).max:
            _fail(path, f"{where} holds a value above {np.iinfo(np.int64).max}")
        data = np.asarray(data, dtype=np.int64)
    return data


def _arrays(f, path, facts: dict) -> dict:
    group = member(f, RULES, h5py.Group)
    if group is None:
        _fail(path, f"no group /{RULES} (a rule-base file holds its rules there)")
    n = facts["rules"]
    out = {name: _array(group, path, name, kind, (n, *tail)) for name, (kind, tail) in FIXED.items()}
    for sub, expected in (("genes", set(facts["genes"])), ("traits", set(facts["traits"]))):
        g = member(group, sub, h5py.Group)
        found = set(members(g)) if g is not None else set()
        if found != expected:
            extra, missing = sorted(found - expected), sorted(expected - found)
            _fail(path, f"/{RULES}/{sub} holds {sorted(found)}, expected {sorted(expected)} (the root attribute "
                        f"{sub}{'; not named: ' + ', '.join(extra) if extra else ''}"
                        f"{'; missing: ' + ', '.join(missing) if missing else ''})")  # fmt: skip
    for name, shape in facts["genes"].items():
        out[f"genes/{name}"] = _array(group, path, f"genes/{name}", "f", (n, *shape))
    for name in facts["traits"]:
        out[f"traits/{name}"] = _array(group, path, f"traits/{name}", "f", (n,))
    hidden = out["hidden"]
    if hidden.min() < 0 or hidden.max() > facts["hidden_max"]:
        _fail(path, f"/{RULES}/hidden holds {int(hidden.min())} .. {int(hidden.max())}, expected connected "
                    f"hidden nodes in 0 .. hidden_max ({facts['hidden_max']})")  # fmt: skip
    for rate in ("mu", "psi", "omega"):
        values = out[rate]
        if values.min() < 0 or values.max() > 1:
            _fail(path, f"/{RULES}/{rate} holds {values.min():g} .. {values.max():g}, expected rates in [0, 1]")
    return out


def read_rule_file(path) -> RuleFile:
    """Read and check the rule-base file at ``path`` (see the module docstring);
    a :class:`~ncs_des.errors.HistoryError` line for the first problem."""
    p = Path(path)
    if not p.is_file():
        _fail(p, "no such rule-base file" if not p.exists() else "not a regular file, expected a rule-base file")
    if not h5py.is_hdf5(p):
        _fail(p, "not an HDF5 file, expected a rule-base file (ncs-des export writes one)")
    try:
        f = h5py.File(p, "r")
    except H5_ERRORS as exc:
        raise HistoryError(f"{p}: cannot read HDF5 file ({library_message(exc)})") from None
    try:
        with f:
            facts = _facts(f, p)
            arrays = _arrays(f, p, facts)
            scenario, resolved = text_dataset(f, "scenario"), text_dataset(f, "scenario_resolved")
    except H5_ERRORS as exc:  # anything the library raises past the guarded readers: the file is damaged
        raise HistoryError(f"{p}: cannot read the rule-base file ({library_message(exc)})") from None
    return RuleFile(p, facts, arrays, scenario or "", resolved or "")
