"""Damaged histories (issue 10): every reader gives one line, never a traceback.

One small real history (and one partial folder) is made per module; each
damage case damages a copy of it (with h5py, or by flipping a bit of the
file) and every command that reads the damaged part must refuse it: its
library function raises :class:`HistoryError` with one line naming the file
and the object, and the CLI (``main``, in this process) exits 2 with that
line after ``ncs-des: error:`` and no traceback -- every command for the
damages the probe found, ``summary`` for the others.  A
property test overwrites or truncates the file at random: ``summary`` reads
it or raises HistoryError, nothing else (and never crashes the process).

The random damage spares the file's global heap collections (where HDF5
keeps variable-length strings: the scenario, text attributes): HDF5 2.0.0
loops forever reading some damaged ones (a heap object's size field 3 made
131 is enough), which no reader can turn into a line.
"""

from __future__ import annotations

import random
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ncs_des import analysis as an
from ncs_des.analysis.cells import maze_at
from ncs_des.config.loading import load
from ncs_des.errors import HistoryError
from ncs_des.history.schema import END_FILE, RUN_FILE, run_folder
from ncs_des.history.segments import RunWriter, write_root
from ncs_des.plotting.figures import plot_history

from helpers import assert_usage_error, cli

REPO = Path(__file__).resolve().parents[1]
WOODS1 = REPO / "scenarios" / "woods1.toml"
SMALL = ["run.trials=30", "run.exploit_trials=5", "run.runs=2", "learner.population=50"]
COMMANDS = ("summary", "plot", "cells")
STEPS = "runs/0/trials/steps"


# ------------------------------------------------------------- the damages
def replace(path: str, kind: str, data=None):
    """The object at ``path`` replaced by a group, or by a dataset of ``data``."""

    def damage(f):
        del f[path]
        f.create_group(path) if kind == "group" else f.create_dataset(path, data=data)

    return damage


def set_attribute(obj: str, name: str, value):
    def damage(f):
        f[obj].attrs[name] = value

    return damage


def flip_byte(path: Path, offset: int, mask: int = 0x10) -> None:
    with open(path, "r+b") as fh:
        fh.seek(offset)
        byte = fh.read(1)[0]
        fh.seek(offset)
        fh.write(bytes([byte ^ mask]))


def flip_chunk(dataset: str):
    """A bit flipped in the middle of the dataset's first (compressed) chunk."""

    def damage(path: Path):
        with h5py.File(path, "r") as f:
            ds = f[dataset]
            assert ds.compression == "gzip" and ds.fletcher32
            info = ds.id.get_chunk_info(0)
        flip_byte(path, info.byte_offset + info.size // 2)

    return damage


def flip_dimension(path: Path) -> None:
    """A bit flipped in the object header of /runs/0/trials/steps: its length
    (30) becomes 286, more than its maximum, and HDF5 refuses to open it."""
    with h5py.File(path, "r") as f:
        ds = f[STEPS]
        header, n = h5py.h5o.get_info(ds.id).addr, ds.shape[0]
    dims = path.read_bytes().index(n.to_bytes(8, "little"), header)  # the dataspace message: current dims first
    flip_byte(path, dims + 1, 0x01)


def write_file(name: str, text: str):
    def damage(partial: Path):
        (run_folder(partial, 0) / name).write_text(text, encoding="utf-8")

    return damage


class Case(NamedTuple):
    """A damage: ``damage`` of a copy of ``source`` ("file": a function of the
    open h5py.File; "path": of the file's path; "partial": of the partial
    folder), ``says`` what the line says, ``commands`` read the damaged part.
    Each command's library function is called; the processes run are every
    command for the damages the probe found (``probed``), else the first."""

    source: str
    damage: Callable
    says: str
    commands: tuple[str, ...] = COMMANDS
    probed: bool = False


STRINGS = np.array(["a"] * 30, dtype=h5py.string_dtype())
CASES = {
    "format_version": Case("file", set_attribute("/", "format_version", "abc"),
                           "root attribute format_version is 'abc', expected a whole number", probed=True),
    "metadata-bit": Case("path", flip_dimension, "/runs/0/trials/steps: cannot be read, the file is damaged",
                         probed=True),
    "run-dataset": Case("file", replace("runs/0", "dataset", np.arange(3)), "/runs/0 is a dataset, expected a group",
                        probed=True),
    "trials-dataset": Case("file", replace("runs/0/trials", "dataset", np.arange(3)),
                           "/runs/0/trials is a dataset, expected a group", probed=True),
    "steps-strings": Case("file", replace(STEPS, "dataset", STRINGS),
                          "/runs/0/trials/steps holds strings, expected numbers", probed=True),
    "scenario_resolved-json": Case("file", replace("scenario_resolved", "dataset", "{not json"),
                                   "/scenario_resolved is not valid JSON", probed=True),
    "plugins-json": Case("file", set_attribute("/", "plugins", "{oops"), "root attribute plugins is not valid JSON",
                         probed=True),
    "steps-chunk-bit": Case("path", flip_chunk(STEPS),
                            "/runs/0/trials/steps: data fails its checksum (the file is damaged)",
                            ("summary", "plot"), probed=True),
    "snapshot-chunk-bit": Case("path", flip_chunk("runs/0/snapshots/fitness"),
                               "/runs/0/snapshots/fitness: data fails its checksum (the file is damaged)", ("cells",),
                               probed=True),
    "runs-dataset": Case("file", replace("runs", "dataset", np.arange(3)), "/runs is a dataset, expected a group"),
    "trial_arrays-dataset": Case("file", replace("runs/0/trial_arrays", "dataset", np.arange(3)),
                                 "/runs/0/trial_arrays is a dataset, expected a group"),
    "snapshots-dataset": Case("file", replace("runs/0/snapshots", "dataset", np.arange(3)),
                              "/runs/0/snapshots is a dataset, expected a group"),
    "trajectories-dataset": Case("file", lambda f: f.create_dataset("runs/0/trajectories", data=np.arange(3)),
                                 "/runs/0/trajectories is a dataset, expected a group"),
    "steps-group": Case("file", replace(STEPS, "group"), "/runs/0/trials/steps is a group, expected a dataset"),
    "steps-2d": Case("file", replace(STEPS, "dataset", np.ones((30, 2))), "/runs/0/trials/steps is 2-D, expected 1-D"),
    "hidden_counts-1d": Case("file", replace("runs/0/trial_arrays/hidden_counts", "dataset", np.ones(30)),
                             "/runs/0/trial_arrays/hidden_counts is 1-D, expected 2-D"),
    "scenario-numbers": Case("file", replace("scenario", "dataset", np.arange(3)),
                             "/scenario holds values of type int64, expected one string"),
    "scenario_resolved-array": Case("file",
                                    replace("scenario_resolved", "dataset", np.array(["{}", "{}"], dtype=object)),
                                    "/scenario_resolved is an array of shape (2,), expected one string"),
    "scenario_resolved-list": Case("file", replace("scenario_resolved", "dataset", "[1, 2]"),
                                   "/scenario_resolved is JSON but not an object"),
    "changes-without-at_trial": Case("file", replace("scenario_resolved", "dataset", '{"changes": [{"kind": "x"}]}'),
                                     "/scenario_resolved: changes[0].at_trial is null, expected a whole number"),
    "run-attribute": Case("file", set_attribute("runs/0", "trials_done", "many"),
                          "/runs/0 attribute trials_done is 'many', expected a whole number"),
    "snapshot-shapes": Case("file", replace("runs/0/snapshots/mu", "dataset", np.ones((2, 50))),
                            "the snapshot arrays disagree: /runs/0/snapshots/mu has shape (2, 50)"),
    "no-runs": Case("file", lambda f: f.__delitem__("runs"),
                    "holds 0 of the 2 runs it was written with (the file is damaged)"),
    "a-run-lost": Case("file", lambda f: f.__delitem__("runs/1"), "holds 1 of the 2 runs it was written with"),
    "run.json": Case("partial", write_file(RUN_FILE, "{oops"), "runs/0/run.json is not valid JSON"),
    "end.json": Case("partial", write_file(END_FILE, "[1, 2]"), "runs/0/end.json is JSON but not an object"),
}  # fmt: skip

LIBRARY = {
    "summary": lambda path, out: an.summary(path),
    "trials": lambda path, out: an.trials(path, "steps"),
    "plot": lambda path, out: plot_history(path, out),
    "cells": lambda path, out: maze_at(path),
}


def _readers(commands) -> tuple[str, ...]:
    """The library functions of the commands (``trials`` reads what ``summary`` reads)."""
    return tuple(commands) + (("trials",) if "summary" in commands else ())


CLI_PAIRS = [(name, command) for name, case in CASES.items() for command in case.commands[: None if case.probed else 1]]
LIBRARY_PAIRS = [(name, reader) for name, case in CASES.items() for reader in _readers(case.commands)]


# ------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def sources(tmp_path_factory):
    """A small real history (2 runs of 30 trials, with snapshots) and a
    partial folder (root and run 0's run.json, killed before its first flush)."""
    d = tmp_path_factory.mktemp("sources")
    good = d / "good.h5"
    proc = cli(REPO, "run", WOODS1, "-o", good, "--no-progress", *[a for s in SMALL for a in ("--set", s)])
    assert proc.returncode == 0, proc.stderr
    loaded = load(WOODS1, SMALL)
    partial = d / "good.h5.partial"
    partial.mkdir()
    write_root(partial, loaded, 2)
    RunWriter(run_folder(partial, 0), loaded.config.record, 29, attrs={"run_index": 0})
    assert an.summary(partial)["runs"] == 1  # it reads, before it is damaged
    return {"file": good, "partial": partial}


@pytest.fixture(scope="module")
def damaged(sources, tmp_path_factory):
    """Case name -> the damaged copy."""
    d = tmp_path_factory.mktemp("damaged")
    out = {}
    for name, case in CASES.items():
        if case.source == "partial":
            path = shutil.copytree(sources["partial"], d / f"{name}.h5.partial")
            case.damage(path)
        else:
            path = Path(shutil.copy(sources["file"], d / f"{name}.h5"))
            if case.source == "path":
                case.damage(path)
            else:
                with h5py.File(path, "r+") as f:
                    case.damage(f)
        out[name] = path
    return out


@pytest.fixture(scope="module")
def cli_results(damaged, tmp_path_factory):
    """(case, command) -> what ``ncs-des`` returned (status, stdout, stderr),
    run in this process (a crash of HDF5 is what the probe below looks for)."""
    figures = tmp_path_factory.mktemp("figures")
    out = {}
    for case, command in CLI_PAIRS:
        extra = ("-o", figures / case) if command == "plot" else ()
        out[case, command] = cli(REPO, command, damaged[case], *extra)
    return out


# ------------------------------------------------------------- the cases
@pytest.mark.parametrize(("case", "command"), CLI_PAIRS, ids=[f"{c}-{m}" for c, m in CLI_PAIRS])
def test_the_command_says_one_line(cli_results, damaged, case, command):
    line = assert_usage_error(cli_results[case, command])
    assert str(damaged[case]) in line, line
    assert CASES[case].says in line, line


@pytest.mark.parametrize(("case", "reader"), LIBRARY_PAIRS, ids=[f"{c}-{r}" for c, r in LIBRARY_PAIRS])
def test_the_library_raises_history_error(damaged, tmp_path, case, reader):
    with pytest.raises(HistoryError) as err:
        LIBRARY[reader](damaged[case], tmp_path)
    message = str(err.value)
    assert "\n" not in message
    assert message.startswith(f"{damaged[case]}: "), message
    assert CASES[case].says in message, message


def test_the_packed_history_checksums_its_compressed_datasets(sources):
    """Every compressed dataset of a packed history carries a Fletcher-32 checksum."""
    with h5py.File(sources["file"], "r") as f:
        compressed = []
        f.visititems(lambda name, obj: compressed.append(obj) if getattr(obj, "compression", None) else None)
        assert compressed and all(ds.fletcher32 for ds in compressed)


# ------------------------------------------------------------- random damage
def global_heaps(raw: bytes) -> list[tuple[int, int]]:
    """Byte ranges of the HDF5 file's global heap collections ("GCOL", then version, reserved, size)."""
    spans, at = [], raw.find(b"GCOL")
    while at >= 0:
        spans.append((at, at + int.from_bytes(raw[at + 8 : at + 16], "little")))
        at = raw.find(b"GCOL", at + 4)
    return spans


def damaged_bytes(raw: bytes, overwrites, cut) -> bytes:
    """``raw`` with each ``(fraction, data)`` of ``overwrites`` written at that
    fraction of its length, but for its global heaps (see the module's doc),
    then cut to ``cut`` of its length (None: not cut)."""
    data = bytearray(raw)
    for at, chunk in overwrites:
        start = int(at * (len(data) - 1))
        data[start : start + len(chunk)] = chunk[: len(data) - start]
    for start, end in global_heaps(raw):
        data[start:end] = raw[start:end]
    return bytes(data if cut is None else data[: int(cut * len(data))])


FRACTION = st.floats(0.0, 1.0, exclude_max=True)
OVERWRITES = st.lists(st.tuples(FRACTION, st.binary(min_size=1, max_size=64)), min_size=1, max_size=3)


@settings(max_examples=60, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
@given(overwrites=OVERWRITES | st.just([]), cut=st.none() | FRACTION)
def test_random_damage_is_read_or_refused_in_one_line(sources, tmp_path_factory, overwrites, cut):
    if not overwrites and cut is None:
        return  # no damage
    path = tmp_path_factory.getbasetemp() / "random.h5"
    path.write_bytes(damaged_bytes(sources["file"].read_bytes(), overwrites, cut))
    try:
        an.summary(path)
    except HistoryError as exc:
        assert "\n" not in str(exc) and str(exc).startswith(f"{path}: "), str(exc)


#: in a process of its own: a damage that crashed HDF5 would kill it (a signal, not exit 0)
CRASH_PROBE = """
import random, sys
from pathlib import Path
sys.path.insert(0, {tests!r})
from test_damaged_histories import damaged_bytes
from ncs_des import analysis as an
from ncs_des.analysis.cells import maze_at
from ncs_des.errors import HistoryError
raw, rng, out = Path(sys.argv[1]).read_bytes(), random.Random(int(sys.argv[2])), Path(sys.argv[3])
for _ in range(int(sys.argv[4])):
    overwrites = [(rng.random(), rng.randbytes(rng.randint(1, 64))) for _ in range(rng.randint(0, 3))]
    out.write_bytes(damaged_bytes(raw, overwrites, rng.choice([None, rng.random()])))
    for read in (an.summary, maze_at):
        try:
            read(out)
        except HistoryError:
            pass
"""


@pytest.mark.slow
def test_random_damage_never_crashes_the_process(sources, tmp_path):
    probe, seed = CRASH_PROBE.format(tests=str(Path(__file__).parent)), random.randrange(1 << 30)
    proc = subprocess.run(
        [sys.executable, "-c", probe, str(sources["file"]), str(seed), str(tmp_path / "r.h5"), "25"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, (f"seed {seed}", proc.returncode, proc.stderr[-2000:])
