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
from ncs_des.runs import memory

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
        m.setattr(runner, "finish", lambda partial, out, made=None: None)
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


@pytest.mark.slow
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


def test_a_segment_whose_rows_are_not_its_trials_is_refused_in_one_line(tmp_path, folder12):
    partial = Path(shutil.copytree(folder12, tmp_path / "copy.h5.partial"))
    seg = sorted(partial.glob("runs/0/seg-*.npz"))[3]
    arrays = dict(np.load(seg))
    arrays["trials/steps"] = np.concatenate([arrays["trials/steps"]] * 2)  # two rows for its one trial
    np.savez(seg, **arrays)
    with pytest.raises(HistoryError, match="trials/steps arrays do not fit together"):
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



# ---------------------------------------------------- the disk estimate
def _estimate(scenario: Path, *sets) -> dict:
    from ncs_des.worlds.registry import make_world

    loaded = load(scenario, list(sets))
    world = make_world(loaded.config.world, loaded.base_dir, np.random.default_rng(0))
    return memory.disk_estimate(loaded.config, world.n_inputs, world.n_actions)


def test_the_disk_estimate_is_within_a_factor_of_the_real_history(tmp_path, folder12):
    parts = _estimate(folder12.parent / "s12.toml")
    real = sum(p.stat().st_size for p in folder12.glob("runs/*/*.npz"))  # segments and snapshots
    assert 0.8 * real < sum(parts.values()) < 1.5 * real, (parts, real)
    packed = pack(folder12, tmp_path / "out.h5").stat().st_size
    assert packed < sum(parts.values()), (packed, parts)  # OUT.h5 is compressed
    one = sum(a.nbytes for a in np.load(sorted(folder12.glob("runs/0/snap-*.npz"))[0]).values())
    assert parts["snapshots"] == 12 * (one - 2 * 8 + memory.SNAPSHOT_FILE_BYTES)  # trial and step aside: exact


def test_validate_states_the_history_size_against_the_free_disk(tmp_path, capsys, monkeypatch):
    scenario = tmp_path / "s.toml"
    scenario.write_text(SCENARIO.format(trials=400, population=1000), encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    assert main(["validate", str(scenario)]) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1 and "; history about 376.5 MiB on disk (snapshots 373.5 MiB" in out, out
    assert f"free in {tmp_path}" in out, out


def test_a_history_that_cannot_fit_on_the_disk_is_refused_before_anything_is_written(tmp_path, capsys, monkeypatch):
    scenario = tmp_path / "s.toml"
    scenario.write_text(SCENARIO.format(trials=400, population=1000), encoding="utf-8")
    monkeypatch.setattr(memory, "free_disk", lambda folder: 100 << 20)  # 100 MiB free
    for argv in (["validate", str(scenario)], ["run", str(scenario), "-o", str(tmp_path / "out.h5")]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"ncs-des: error: {scenario}: record.snapshot_every: with 1, "), err
        assert "needs at least 375.9 MiB on disk (the snapshots: 373.5 MiB), more than the 100.0 MiB free" in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]
