"""What ``--resume`` finds, and whether it may continue it.

:func:`resume_state` says what is at an output (a partial history to continue,
a history complete already, beside the partial folder it was packed from or
alone, or nothing); :func:`check_resumable` refuses to continue a partial
history with anything that could change its results (the format, a package's
version, the scenario text, a ``--set`` value, an input file, a plugin), the
first difference named.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import h5py

from ..config.loading import Loaded
from ..errors import OutputError
from ..history.assemble import is_partial
from ..history.atomic import read_json
from ..history.schema import CHECKPOINT_FILE, FORMAT_VERSION, ROOT_FILE, partial_path, run_folder
from ..history.segments import versions
from ..plugins.registry import select as select_plugins
from . import checkpoint
from .inputs import digests
from .partial import STAMP, stamp_of


def resume_state(out: Path, loaded: Loaded | None, start_if_none: bool = True) -> str:
    """What ``--resume`` finds at ``out``: ``"continue"`` (a partial history),
    ``"finished"`` (``out`` complete beside the partial folder it was packed
    from: a stop or a kill came while the run finished), ``"complete"``
    (``out`` and no partial folder), ``"fresh"`` (nothing, and
    ``start_if_none``); anything else is refused in one line."""
    out, partial = Path(out), partial_path(out)
    there = os.path.lexists(partial)
    if out.is_file() and (not there or _packed_from(partial, out, loaded)):
        return "finished" if there else "complete"
    if is_partial(partial):
        return "continue"
    if there:
        raise OutputError(f"{partial}: cannot resume: it has no {ROOT_FILE} (half deleted?); "
                          "pass --force to discard it")
    if start_if_none:
        return "fresh"
    raise OutputError(f"{out}: nothing to resume (neither {partial.name} nor {out.name} is "
                      "there); run without --resume")


def _packed_from(partial: Path, out: Path, loaded: Loaded | None) -> bool:
    """Whether history ``out`` is the packing of ``partial``: the file its stamp
    names; or, for a partial folder half deleted before stamps existed (no root
    file left), a history of the same scenario text and ``--set`` values."""
    try:
        if (partial / STAMP).is_file():
            return read_json(partial / STAMP) == stamp_of(out)
        if (partial / ROOT_FILE).exists() or loaded is None:
            return False
        with h5py.File(out, "r") as f:
            return (f["scenario"].asstr()[()] == loaded.text
                    and json.loads(f.attrs.get("overrides", "[]")) == list(loaded.raw_overrides))
    except (OSError, ValueError, KeyError, TypeError):
        return False


def _first_line_difference(a: str, b: str) -> str:
    for n, (x, y) in enumerate(zip(a.splitlines(), b.splitlines(), strict=False), start=1):
        if x != y:
            return f"line {n} is {x!r} here, {y!r} there"
    return f"it has {len(a.splitlines())} lines here, {len(b.splitlines())} there"


def check_resumable(partial: Path, loaded: Loaded) -> None:
    """Refuse to resume a partial history with anything that could change its
    results: the first difference is named."""
    with h5py.File(partial / ROOT_FILE, "r") as root:
        attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in root.attrs.items()}
        text = root["scenario"].asstr()[()]
    where = f"{partial}: cannot resume"
    if int(attrs.get("format_version", 0)) != FORMAT_VERSION:
        raise OutputError(f"{where}: it was written in history format "
                          f"{attrs.get('format_version')}, this is {FORMAT_VERSION}")
    then, now = json.loads(attrs["versions"]), versions()
    for package in sorted(set(then) | set(now)):
        if then.get(package) != now.get(package):
            raise OutputError(f"{where}: it ran with {package} {then.get(package)}, this is "
                              f"{package} {now.get(package)}")
    if text != loaded.text:
        raise OutputError(f"{where}: the scenario {loaded.path} differs from the one it ran "
                          f"({_first_line_difference(loaded.text, text)})")
    given, ran = list(loaded.raw_overrides), json.loads(attrs.get("overrides", "[]"))
    if given != ran:
        raise OutputError(f"{where}: the --set values differ: {given} here, {ran} there")
    for path, digest in json.loads(attrs.get("inputs", "{}")).items():
        if digests(loaded).get(path) != digest:
            raise OutputError(f"{where}: the input {path} has changed since it started")
    then, now = json.loads(attrs.get("plugins", "{}")), select_plugins(loaded.config).provenance()
    for stage in sorted(set(then.get("stages", {})) | set(now["stages"])):
        was, is_ = then.get("stages", {}).get(stage), now["stages"].get(stage)
        if was != is_:
            raise OutputError(f"{where}: stage {stage} was served by {_served(was)}, now it would be by {_served(is_)}")
    if then.get("observers", []) != now["observers"]:
        raise OutputError(f"{where}: the observers were {[_served(o) for o in then.get('observers', [])]}, now "
                          f"{[_served(o) for o in now['observers']]}")
    # read as data before any run resumes: a bad one is refused now, in one line
    for i in range(loaded.config.run.runs):
        saved = run_folder(partial, i) / CHECKPOINT_FILE
        if saved.is_file():
            checkpoint.load(saved)


def _served(provenance: dict | None) -> str:
    if provenance is None:
        return "nothing"
    return f"{provenance['plugin']} ({provenance['package']} {provenance['version']})"
