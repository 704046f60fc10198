"""Issue 25 §9 and the writing side of §8: packing streams, the estimate counts the records
and the disk, and every dataset of a packed history is checksummed."""

from __future__ import annotations

import shutil
import tracemalloc
from pathlib import Path

import h5py
import numpy as np
import pytest

import ncs_des.runs.runner as runner
from ncs_des.cli.main import main
from ncs_des.config.loading import Loaded, load
from ncs_des.errors import HistoryError
from ncs_des.history import assemble, checksum
from ncs_des.history.assemble import pack
from ncs_des.history.reader import births

#: a small Woods1 scenario: every trial a snapshot (and a segment)
SCENARIO = """\
[world]
kind = "grid"
map = "woods1"

[learner]
population = {population}

[run]
trials = {trials}
exploit_trials = 0
runs = 1
seed = 3
max_steps_per_trial = 50

[record]
snapshot_every = 1
"""


def _loaded(folder: Path, trials: int, population: int = 40) -> Loaded:
    path = folder / f"s{trials}.toml"
    path.write_text(SCENARIO.format(trials=trials, population=population), encoding="utf-8")
    return load(path)


def _partial(folder: Path, trials: int, population: int = 30) -> Path:
    """A complete, unpacked partial folder of ``trials`` trials, a snapshot each."""
    out = folder / f"h{trials}.h5"
    with pytest.MonkeyPatch.context() as m:
        m.setattr(runner, "finish", lambda partial, out: None)
        runner.run_scenario(_loaded(folder, trials, population), out)
    return out.with_name(out.name + ".partial")


@pytest.fixture(scope="module")
def folder12(tmp_path_factory) -> Path:
    """One partial folder of 12 trials for the tests that only read it."""
    return _partial(tmp_path_factory.mktemp("partial"), 12)


def _peak(partial: Path, out: Path) -> int:
    tracemalloc.start()
    try:
        pack(partial, out)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def _datasets(path) -> dict:
    found = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, obj: found.__setitem__(name, obj[()]) if isinstance(obj, h5py.Dataset) else None)
    return found


def test_peak_memory_of_packing_does_not_grow_with_the_number_of_snapshots(tmp_path, monkeypatch):
    small, large = _partial(tmp_path, 10), _partial(tmp_path, 40)
    one = sum(a.nbytes for a in np.load(sorted(small.glob("runs/0/snap-*.npz"))[0]).values())
    # buffers of 4 snapshots and one segment (the defaults, 64 and 16 MiB, hold thousands of these)
    monkeypatch.setattr(assemble, "SNAPSHOT_BUFFER", 4 * one, raising=False)
    monkeypatch.setattr(assemble, "ROWS_BUFFER", 1, raising=False)  # rows written segment by segment
    peaks = {n: _peak(p, tmp_path / f"p{n}.h5") for n, p in ((10, small), (40, large))}
    # whole stacks (before): 40 snapshots need 4 times the memory of 10; streamed, about the same
    assert peaks[40] < 1.3 * peaks[10] + 100_000, (peaks, one)
    assert 40 * one > 2 * peaks[10], (peaks, one)  # the stack of 40 would not fit in what packing used
    with h5py.File(tmp_path / "p40.h5", "r") as f:
        assert f["runs/0/snapshots/fitness"].shape == (40, 30)


def test_packed_datasets_are_those_of_stacking_and_concatenating_the_files(tmp_path, monkeypatch, folder12):
    partial = folder12
    pack(partial, tmp_path / "default.h5")
    # tiny buffers: many blocks, rows written segment by segment
    monkeypatch.setattr(assemble, "SNAPSHOT_BUFFER", 1, raising=False)
    monkeypatch.setattr(assemble, "ROWS_BUFFER", 1, raising=False)
    pack(partial, tmp_path / "tiny.h5")
    a, b = _datasets(tmp_path / "default.h5"), _datasets(tmp_path / "tiny.h5")
    assert a.keys() == b.keys()
    for name in a:
        assert np.asarray(a[name]).dtype == np.asarray(b[name]).dtype, name
        assert np.array_equal(a[name], b[name], equal_nan=np.asarray(a[name]).dtype.kind == "f"), name
    snaps = [np.load(p) for _, p in sorted((int(p.stem[5:]), p) for p in partial.glob("runs/0/snap-*.npz"))]
    np.testing.assert_array_equal(a["runs/0/snapshots/fitness"], np.stack([s["fitness"] for s in snaps]))
    np.testing.assert_array_equal(a["runs/0/snapshots/trial"], np.arange(1, 13))
    np.testing.assert_array_equal(a["runs/0/trials/trial"], np.arange(12))
    with h5py.File(tmp_path / "default.h5", "r") as f:
        fitness = f["runs/0/snapshots/fitness"]
        with h5py.File(tmp_path / "guess.h5", "w") as g:  # the chunks of chunks=True, as before streaming
            assert fitness.chunks == g.create_dataset("x", shape=fitness.shape, dtype=fitness.dtype, chunks=True).chunks
        assert fitness.maxshape == fitness.shape


def test_a_snapshot_file_that_does_not_fit_is_refused_in_one_line(tmp_path, folder12):
    partial = Path(shutil.copytree(folder12, tmp_path / "copy.h5.partial"))
    snap = sorted(partial.glob("runs/0/snap-*.npz"))[-1]
    arrays = dict(np.load(snap))
    arrays["fitness"] = arrays["fitness"][:-1]
    np.savez(snap, **arrays)
    with pytest.raises(HistoryError, match="fitness arrays do not fit together"):
        pack(partial, tmp_path / "out.h5")
    assert not (tmp_path / "out.h5").exists()


# ------------------------------------------------------------- checksums
def test_every_dataset_of_a_packed_history_is_checksummed(tmp_path, folder12):
    out = pack(folder12, tmp_path / "out.h5")
    unchecked = []
    with h5py.File(out, "r") as f:
        assert f["runs/0/births/operator"].fletcher32
        assert checksum.verify_file(f) == 2  # /scenario and /scenario_resolved: scalars

        def visit(name, obj):
            if isinstance(obj, h5py.Dataset) and not obj.fletcher32 and checksum.ATTRIBUTE not in obj.attrs:
                unchecked.append(name)

        f.visititems(visit)
    assert unchecked == []


def _flip(path: Path, offset: int) -> None:
    with open(path, "r+b") as fh:
        fh.seek(offset)
        byte = fh.read(1)
        fh.seek(offset)
        fh.write(bytes([byte[0] ^ 0x01]))


def test_a_flipped_byte_in_births_operator_is_refused_in_one_line(tmp_path, folder12, capsys):
    out = pack(folder12, tmp_path / "out.h5")
    with h5py.File(out, "r") as f:
        info = f["runs/0/births/operator"].id.get_chunk_info(0)
    _flip(out, info.byte_offset + info.size // 2)
    with pytest.raises(HistoryError, match=r"/runs/0/births/operator: data fails its checksum"):
        births(out, 0)
    capsys.readouterr()
    assert main(["rules", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("ncs-des: error: ") and "births/operator" in err[0], err


def test_a_flipped_byte_in_the_scenario_text_is_refused_in_one_line(tmp_path, folder12, capsys):
    out = pack(folder12, tmp_path / "out.h5")
    data = out.read_bytes()
    at = data.index(b"max_steps_per_trial = 50")  # the scenario text, in the file's heap
    _flip(out, at + len("max_steps_per_trial = "))  # "50" -> "40": still valid TOML, HDF5 sees nothing
    assert main(["summary", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("ncs-des: error: "), err
    assert "/scenario: data fails its checksum" in err[0], err


def test_checksum_digest_is_of_the_value():
    assert checksum.digest(b"abc") == checksum.digest("abc")
    assert checksum.digest(np.arange(3)) != checksum.digest(np.arange(3).reshape(3, 1))
    assert checksum.digest(np.arange(3, dtype=">i8")) == checksum.digest(np.arange(3, dtype="<i8"))

