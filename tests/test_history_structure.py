"""Issue 25 §2 and §8: readers never act on names a history holds, and a history is checked for structure.

§2: a map path (absolute or ``../``) or a gymnasium ``module:id`` written
inside a history is never opened nor imported by the readers (an audit hook
sees every file opened; a module on ``sys.path`` writes a marker when it is
imported).  §8: structurally wrong histories (rows deleted, short, negative,
NaN or float ``steps``, runs beyond those planned; in partial folders a
missing, overlapping or foreign segment, an ``end.json`` on an unfinished
run, a FIFO, a symbolic link to ``/dev/zero``) are refused in one line, and
the Python API raises only :class:`~ncs_des.errors.HistoryError` for them.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import h5py
import numpy as np
import pytest

from ncs_des import analysis as an
from ncs_des.analysis.cells import maze_at
from ncs_des.analysis.genealogy import genealogy
from ncs_des.analysis.rebuild import rebuild
from ncs_des.cli.main import main
from ncs_des.config.loading import load
from ncs_des.errors import HistoryError
from ncs_des.history import reader
from ncs_des.history.assemble import pack
from ncs_des.history.schema import run_folder
from ncs_des.history.segments import write_root
from ncs_des.runs.keeper import record_run
from ncs_des.worlds.registry import make_world

REPO = Path(__file__).resolve().parents[1]
WOODS1 = REPO / "scenarios" / "woods1.toml"
FROZENLAKE = REPO / "scenarios" / "frozenlake.toml"
SMALL = ["run.trials=20", "run.runs=2", "run.exploit_trials=5", "learner.population=60",
         "record.flush_every=5", "record.snapshot_every=10", "record.births=true"]  # fmt: skip

# ----------------------------------------------------------- what is opened
_opened: list[str] = []
_watching = threading.Event()


def _audit(event, args):
    if _watching.is_set() and event == "open" and isinstance(args[0], (str, bytes, os.PathLike)):
        _opened.append(os.fsdecode(args[0]))


sys.addaudithook(_audit)  # (cannot be removed: it records only while _watching is set)


def opened_while(fn):
    """The files ``fn()`` opened, and what it returned or raised."""
    _opened.clear()
    _watching.set()
    try:
        result = fn()
    except Exception as exc:  # noqa: BLE001 - returned to the test to check
        result = exc
    finally:
        _watching.clear()
    return [str(Path(p).resolve()) for p in _opened], result


def one_line(capsys, status: int, argv) -> str:
    """``main(argv)``'s status must be ``status``, with one ``ncs-des: error:`` line."""
    assert main([str(a) for a in argv]) == status
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("ncs-des: error:"), err
    return err[0]


# ------------------------------------------------------------- fixtures
def _partial(folder: Path, scenario: Path, overrides) -> Path:
    loaded = load(scenario, overrides)
    partial = folder / "h.h5.partial"
    partial.mkdir()
    write_root(partial, loaded, loaded.config.run.runs, world=make_world(loaded.config.world, loaded.base_dir))
    for index in range(loaded.config.run.runs):
        assert record_run(loaded, index, partial)
    return partial


@pytest.fixture(scope="module")
def woods(tmp_path_factory):
    """A finished partial folder of Woods1 (2 runs of 20 trials, segments of 5) and its packed file."""
    d = tmp_path_factory.mktemp("woods")
    partial = _partial(d, WOODS1, SMALL)
    packed = pack(partial, d / "h.h5")
    assert an.summary(packed)["runs"] == 2 and an.summary(partial)["runs"] == 2  # both read, before any damage
    return {"partial": partial, "file": packed}


@pytest.fixture
def file_copy(woods, tmp_path):
    return Path(shutil.copy(woods["file"], tmp_path / "h.h5"))


@pytest.fixture
def partial_copy(woods, tmp_path):
    return Path(shutil.copytree(woods["partial"], tmp_path / "h.h5.partial"))


def _edit_resolved(path: Path, edit) -> None:
    with h5py.File(path, "r+") as f:
        resolved = json.loads(f["scenario_resolved"].asstr()[()])
        edit(resolved)
        del f["scenario_resolved"]
        f.create_dataset("scenario_resolved", data=json.dumps(resolved), dtype=h5py.string_dtype("utf-8"))


# ===================================================================== §2
@pytest.mark.parametrize("how", ["absolute", "dotdot"])
def test_cells_never_reads_a_map_path_a_history_holds(file_copy, tmp_path, capsys, how):
    trap = tmp_path / "elsewhere" / "trap.txt"
    trap.parent.mkdir()
    trap.write_text((REPO / "ncs_des" / "worlds" / "grid" / "maps" / "woods1.txt").read_text())  # a good map
    name = str(trap.with_suffix("")) if how == "absolute" else "../" * 40 + str(trap.with_suffix("")).lstrip("/")

    def crafted(resolved):
        resolved["world"].update(map=name, map_text=None)

    _edit_resolved(file_copy, crafted)
    files, result = opened_while(lambda: maze_at(file_copy))
    assert str(trap.resolve()) not in files
    assert isinstance(result, HistoryError) and "never read from a path" in str(result), result
    line = one_line(capsys, 2, ["cells", file_copy])
    assert "world.map" in line and str(file_copy) in line


@pytest.fixture(scope="module")
def lake(tmp_path_factory):
    """A FrozenLake history (gymnasium world, its spaces embedded) and a module that marks its import."""
    d = tmp_path_factory.mktemp("lake")
    partial = _partial(d, FROZENLAKE, ["run.trials=12", "run.runs=1", "run.exploit_trials=2", "learner.population=40"])
    return pack(partial, d / "lake.h5")


@pytest.mark.parametrize("embedded", [True, False], ids=["spaces-embedded", "spaces-absent"])
def test_readers_never_import_a_gymnasium_module_a_history_names(lake, tmp_path, monkeypatch, capsys, embedded):
    module = f"trap_{os.getpid()}_{int(embedded)}"
    marker = tmp_path / "imported"
    (tmp_path / f"{module}.py").write_text(f"open({str(marker)!r}, 'w').close()\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    history = Path(shutil.copy(lake, tmp_path / "lake.h5"))

    def crafted(resolved):
        assert resolved["world"]["spaces"]["action"] == {"type": "Discrete", "n": 4, "start": 0}
        resolved["world"]["id"] = f"{module}:FrozenLake-v1"
        if not embedded:
            del resolved["world"]["spaces"]

    _edit_resolved(history, crafted)
    assert len(an.rules(history)) == 40 and main(["rules", str(history)]) == 0
    capsys.readouterr()
    line = one_line(capsys, 2, ["cells", history])  # rebuilds the run's world and learner
    if embedded:  # rebuilt from the spaces the history holds
        assert "is not a grid maze" in line
        world, learner, trial = rebuild(history)
        assert (world.n_inputs, world.n_actions, learner.pop.size, trial) == (16, 4, 40, 12)
    else:
        assert "does not hold the spaces of gymnasium world" in line
        with pytest.raises(HistoryError, match="never imports"):
            rebuild(history)
    assert not marker.exists() and module not in sys.modules


def test_a_run_embeds_its_gymnasium_spaces(lake):
    world = reader.resolved_scenario(lake)["world"]
    assert world["spaces"]["observation"] == {"type": "Discrete", "n": 16, "start": 0}


# ===================================================================== §8: packed files
def _delete(path, name):
    with h5py.File(path, "r+") as f:
        del f[name]


def _replace(path, name, values):
    with h5py.File(path, "r+") as f:
        del f[name]
        f[name] = values


def _steps(path):
    with h5py.File(path, "r") as f:
        return f["runs/0/trials/steps"][()]


PACKED = {
    "deleted-trials": (lambda p: _delete(p, "runs/0/trials"), "did 20 trials but has no trials/trial"),
    "deleted-steps": (lambda p: _delete(p, "runs/0/trials/steps"), "did 20 trials but has no trials/steps"),
    "short-steps": (lambda p: _replace(p, "runs/0/trials/steps", _steps(p)[:-1]),
                    "has 19 entries, expected one per trial: 20"),
    "negative-steps": (lambda p: _replace(p, "runs/0/trials/steps", _steps(p) * 0 - 1),
                       "steps[0] is -1, expected a count >= 0"),
    "nan-steps": (lambda p: _replace(p, "runs/0/trials/steps", np.where(np.arange(20) == 3, np.nan, _steps(p))),
                  "holds values of type float64, expected whole numbers"),
    "float-steps": (lambda p: _replace(p, "runs/0/trials/steps", _steps(p) + 0.5),
                    "holds values of type float64, expected whole numbers"),
    "extra-run": (lambda p: _copy_group(p, "runs/1", "runs/7"),
                  "/runs/7 is a run beyond the 2 the history was written with"),
    "run-copied": (lambda p: _swap_runs(p), "holds run 1 (attribute run_index), not run 0"),
}  # fmt: skip


def _copy_group(path, src, dst):
    with h5py.File(path, "r+") as f:
        f.copy(f[src], dst)


def _swap_runs(path):
    with h5py.File(path, "r+") as f:
        del f["runs/0"]
        f.copy(f["runs/1"], "runs/0")


@pytest.mark.parametrize("case", list(PACKED))
def test_a_structurally_wrong_history_file_is_refused(file_copy, capsys, case):
    damage, says = PACKED[case]
    damage(file_copy)
    with pytest.raises(HistoryError) as caught:
        an.summary(file_copy)
    assert says in str(caught.value), caught.value
    line = one_line(capsys, 2, ["summary", file_copy])
    assert says in line and str(file_copy) in line


def _external_link(path, trap):
    with h5py.File(trap, "w") as t:
        t["steps"] = _steps(path)
    with h5py.File(path, "r+") as f:
        del f["runs/0/trials/steps"]
        f["runs/0/trials/steps"] = h5py.ExternalLink(str(trap), "/steps")


def _external_storage(path, trap):
    steps = _steps(path)
    trap.write_bytes(steps.tobytes())
    with h5py.File(path, "r+") as f:
        del f["runs/0/trials/steps"]
        f.create_dataset(
            "runs/0/trials/steps", shape=steps.shape, dtype=steps.dtype, external=[(str(trap), 0, steps.nbytes)]
        )


def _virtual(path, trap):
    steps = _steps(path)
    with h5py.File(trap, "w") as t:
        t["steps"] = steps
    layout = h5py.VirtualLayout(shape=steps.shape, dtype=steps.dtype)
    layout[:] = h5py.VirtualSource(str(trap), "steps", shape=steps.shape)
    with h5py.File(path, "r+") as f:
        del f["runs/0/trials/steps"]
        f["runs/0/trials"].create_virtual_dataset("steps", layout)


@pytest.mark.parametrize(("damage", "says"), [(_external_link, "is a link to another file"),
                                              (_external_storage, "holds data stored in other files"),
                                              (_virtual, "holds data stored in other files")],
                         ids=["external-link", "external-storage", "virtual-dataset"])  # fmt: skip
def test_a_history_file_never_opens_another_file(file_copy, tmp_path, capsys, damage, says):
    """(HDF5 opens the other file in C, unseen by the audit hook: before this check, the
    history was read, steps and all, from the other file.)"""
    trap = tmp_path / "elsewhere.bin"
    damage(file_copy, trap)
    with pytest.raises(HistoryError, match=f"/runs/0/trials/steps {says}"):
        an.summary(file_copy)
    assert says in one_line(capsys, 2, ["summary", file_copy])


def test_a_complete_partial_is_read_whole(woods):
    assert an.summary(woods["partial"])["runs"] == 2
    assert reader.trials(woods["partial"], "steps").shape == (2, 20)


# ===================================================================== §8: partial folders
def _segment(partial, run, first) -> Path:
    return run_folder(partial, run) / f"seg-{first:09d}.npz"


def _overlap(partial):
    with np.load(_segment(partial, 0, 5)) as data:
        arrays = dict(data)
    arrays["_segment"] = np.array([3, 8, arrays["_segment"][2]], dtype=np.int64)
    np.savez(_segment(partial, 0, 3), **arrays)


def _fifo(partial):
    _segment(partial, 0, 5).unlink()
    os.mkfifo(_segment(partial, 0, 5))


def _symlink_out(partial):
    """The segment moved out of the folder and linked to (a reader opens only the history's own files)."""
    outside = partial.parent / "outside.npz"
    shutil.move(_segment(partial, 0, 5), outside)
    os.symlink(outside, _segment(partial, 0, 5))


PARTIAL = {
    "missing-middle-segment": (lambda p: _segment(p, 0, 5).unlink(), "trials 5..9 are missing (a segment is missing)"),
    "overlapping-segments": (_overlap,
                             "begins at trial 3, inside the trials 0..4 of the segments before it (segments overlap)"),
    "segment-of-another-run": (lambda p: shutil.copy(_segment(p, 1, 5), _segment(p, 0, 5)),
                               "belongs to run 1, not to this run (run 0): a segment was copied from another run"),
    "end-on-unfinished-run": (lambda p: _segment(p, 0, 15).unlink(),
                              "/runs/0 is marked complete after 15 of its 20 trials"),
    "extra-run": (lambda p: shutil.copytree(run_folder(p, 1), run_folder(p, 7)), "/runs/7 is a run beyond the 2"),
    "run-folder-a-file": (lambda p: (shutil.rmtree(run_folder(p, 0)), run_folder(p, 0).write_text("x")),
                          "runs/0 is a file, expected a folder of the history"),
    "fifo-segment": (_fifo, "runs/0/seg-000000005.npz is a FIFO, expected a regular file"),
    "symlinked-segment": (_symlink_out, "runs/0/seg-000000005.npz is a symbolic link, expected a regular file"),
}  # fmt: skip


def within(fn, path: Path):
    """``fn()``'s result or exception, or a failure if it has not returned once a
    reader blocks on the FIFO in ``path`` (then unblocked, so the test ends)."""
    box = {}

    def target():
        try:
            box["result"] = fn()
        except BaseException as exc:  # noqa: BLE001 - MemoryError included
            box["result"] = exc

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    thread.join(60)  # a guard against a hang only: a check returns in milliseconds
    if thread.is_alive():
        fifo = _segment(path, 0, 5)
        fd = os.open(fifo, os.O_WRONLY | os.O_NONBLOCK)  # the reader is waiting: let it go
        os.close(fd)
        thread.join()
        pytest.fail("the reader blocked on a FIFO")
    return box["result"]


@pytest.mark.parametrize("case", list(PARTIAL))
def test_a_structurally_wrong_partial_is_refused(partial_copy, capsys, case):
    damage, says = PARTIAL[case]
    damage(partial_copy)
    result = within(lambda: an.summary(partial_copy), partial_copy)
    assert isinstance(result, HistoryError) and says in str(result), repr(result)
    line = one_line(capsys, 2, ["summary", partial_copy])
    assert says in line


def _strip_origin(partial, run, first):
    path = _segment(partial, run, first)
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files if k != "_origin"}
    np.savez(path, **arrays)


def test_segments_without_origin_come_only_first(partial_copy):
    """A run begun by an older ncs-des (no ``_origin``) and resumed by this one reads; a
    segment without ``_origin`` after ones with it (copied in) is refused."""
    for first in (0, 5):
        _strip_origin(partial_copy, 0, first)
    assert reader.trials(partial_copy, "steps").shape == (2, 20)
    _strip_origin(partial_copy, 1, 10)
    with pytest.raises(
        HistoryError, match="seg-000000010.npz does not say which run it belongs to, but the segments before it do"
    ):
        an.summary(partial_copy)


READERS = {
    "summary": an.summary,
    "trials": lambda p: reader.trials(p, "steps"),
    "trials_frame": an.trials_frame,
    "cells": maze_at,
    "rules": an.rules,
    "genealogy": lambda p: genealogy(p, 0),
}


@pytest.mark.parametrize("damage", ["fifo-segment", "symlinked-segment", "run-folder-a-file"])
@pytest.mark.parametrize("name", list(READERS))
def test_every_reader_refuses_a_partial_with_other_than_its_own_files(partial_copy, name, damage):
    PARTIAL[damage][0](partial_copy)
    result = within(lambda: READERS[name](partial_copy), partial_copy)
    assert isinstance(result, HistoryError), repr(result)


def test_a_segment_linked_to_dev_zero_is_refused_without_reading_it(partial_copy):
    """In a process whose memory is capped (before this check, ``/dev/zero`` was read until
    memory ran out: a MemoryError, or the machine's OOM killer)."""
    _segment(partial_copy, 0, 5).unlink()
    os.symlink("/dev/zero", _segment(partial_copy, 0, 5))
    cap = "import resource, sys; resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30)); "
    code = cap + "from ncs_des.cli.main import main; sys.exit(main(sys.argv[1:]))"
    proc = subprocess.run(
        [sys.executable, "-c", code, "summary", str(partial_copy)], capture_output=True, text=True, timeout=300
    )
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr[-500:]
    assert "runs/0/seg-000000005.npz is a symbolic link, expected a regular file" in lines[0]


def test_trials_frame_raises_only_history_errors_for_rows_that_do_not_fit(file_copy):
    with h5py.File(file_copy, "r+") as f:
        reward = f["runs/0/trials/reward"][()]
        del f["runs/0/trials/reward"]
        f["runs/0/trials/reward"] = reward[:7]
    with pytest.raises(HistoryError, match="reward has 7 entries, expected one per trial: 20"):
        an.trials_frame(file_copy)

