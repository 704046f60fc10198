"""A history describes itself: units and a description on every dataset, a ``trial`` dimension scale that
xarray reads, every name documented in docs/history.md, and a format version the readers check."""

from __future__ import annotations

import shutil
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
import xarray as xr

from ncs_des import analysis as an
from ncs_des.errors import HistoryError
from ncs_des.history.names import NAMES, describe, markdown
from ncs_des.history.schema import FORMAT_VERSION, READABLE_VERSIONS

from helpers import cli

REPO = Path(__file__).resolve().parents[1]
QUIET = ("--set", "run.runs=1", "--no-progress")


@pytest.fixture(scope="module")
def histories(tmp_path_factory):
    """A Woods1 run with constructivism and an arena run logging actions and paths."""
    folder = tmp_path_factory.mktemp("described")
    woods = ("--set", "run.trials=60", "--set", "run.exploit_trials=10", "--set", "record.snapshot_every=30", *QUIET)
    assert cli(folder, "run", REPO / "scenarios" / "woods1-constructivism.toml", "-o", "w.h5", *woods).returncode == 0
    arena = ("--set", "run.trials=3", "--set", "learner.population=60", "--set", "record.actions_every=1", *QUIET)
    assert cli(folder, "run", REPO / "scenarios" / "phototaxis.toml", "-o", "p.h5", *arena).returncode == 0
    return folder


def datasets(f: h5py.File) -> dict[str, h5py.Dataset]:
    found = {}

    def visit(path, obj):  # (returning anything but None would stop the visit)
        if isinstance(obj, h5py.Dataset):
            found[path] = obj

    f.visititems(visit)
    return found


@pytest.mark.parametrize("name", ["w.h5", "p.h5"])
def test_every_dataset_has_units_and_a_description(histories, name):
    with h5py.File(histories / name, "r") as f:
        found = datasets(f)
        assert any(p.startswith("runs/0/births/") for p in found) and "runs/0/trials/steps" in found
        if name == "p.h5":
            assert "runs/0/trajectories/2" in found and "runs/0/action_logs/0" in found
        for path, ds in found.items():
            units, text = ds.attrs["units"], ds.attrs["description"]
            assert (units, text) == describe(path), path
            assert units != "unknown" and len(text) > 10, f"{path}: the built-ins write no undocumented name"
    assert dict(xr.open_dataset(histories / name, group="runs/0/trials", engine="h5netcdf")["steps"].attrs) == {
        "units": "1", "description": NAMES["trials/steps"][1]}  # fmt: skip


def test_a_name_of_a_plugin_gets_unknown_units_and_says_so():
    assert describe("/runs/3/trials/my_plugins_count") == NAMES["trials/<name>"]
    assert describe("runs/0/trajectories/17") == NAMES["trajectories/<trial>"]
    assert describe("/runs/0/snapshots/genes/my_gene") == NAMES["snapshots/genes/<name>"]
    assert describe("/scenario") == NAMES["scenario"] and describe("/elsewhere/x") == ("unknown", "")


def test_xarray_opens_the_trials_with_a_named_trial_dimension(histories):
    path = histories / "w.h5"
    ds = xr.open_dataset(path, group="runs/0/trials", engine="h5netcdf")
    assert dict(ds.sizes) == {"trial": 60}
    assert ds["trial"].values.tolist() == list(range(60))
    for name in an.trial_names(path):
        assert ds[name].dims == ("trial",), name
        assert np.array_equal(ds[name].values, an.trials(path, name)[0]), name
    assert ds["exploit"].dtype == np.int8 and int(ds["exploit"].sel(trial=slice(50, None)).sum()) == 10
    arrays = xr.open_dataset(path, group="runs/0/trial_arrays", engine="h5netcdf")
    assert arrays["hidden_counts"].dims == ("trial", "hidden") and arrays["hidden"].values.tolist() == [0, 1, 2, 3, 4]
    assert np.array_equal(arrays["hidden_counts"].values, an.hidden_distribution(path)[0])
    assert int(arrays["hidden_counts"].sel(trial=59).sum()) == 1000


@pytest.mark.slow
def test_a_killed_runs_partial_history_reads_as_described_as_a_packed_one(tmp_path):
    """A run killed (SIGKILL) before it packed is read from its folder, in memory, with the same attributes and
    scales."""
    command = [sys.executable, "-m", "ncs_des", "run", str(REPO / "scenarios" / "woods1.toml"), "-o", "k.h5",
               "--set", "run.trials=100000", "--set", "record.flush_every=20", *QUIET]  # fmt: skip
    proc = subprocess.Popen(command, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    run = tmp_path / "k.h5.partial" / "runs" / "0"
    deadline = time.monotonic() + 120
    while len(list(run.glob("seg-*.npz")) if run.is_dir() else []) < 2 and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.kill()
    proc.wait()
    assert not (tmp_path / "k.h5").exists() and len(list(run.glob("seg-*.npz"))) >= 2
    with an.opened(tmp_path / "k.h5.partial") as f:
        found = datasets(f)
        assert "runs/0/births/id" in found and "scenario" in found
        for path, ds in found.items():
            assert (ds.attrs["units"], ds.attrs["description"]) == describe(path), path
        steps = f["runs/0/trials/steps"]
        assert steps.dims[0][0] == f["runs/0/trials/trial"]
        counts = f["runs/0/trial_arrays/hidden_counts"]
        assert (
            counts.dims[0][0] == f["runs/0/trial_arrays/trial"] and counts.dims[1][0] == f["runs/0/trial_arrays/hidden"]
        )
        assert np.array_equal(f["runs/0/trial_arrays/trial"][()], f["runs/0/trials/trial"][()])
        assert len(f["runs/0/trials/trial"]) >= 40


def test_a_format_version_the_reader_does_not_know_is_refused_in_one_line(histories, tmp_path):
    path = tmp_path / "future.h5"
    shutil.copy(histories / "w.h5", path)
    with h5py.File(path, "r+") as f:
        assert f.attrs["format_version"] == FORMAT_VERSION == 3 and READABLE_VERSIONS == (1, 2, 3)
        f.attrs["format_version"] = FORMAT_VERSION + 1
    with pytest.raises(
        HistoryError, match=r"future.h5: history format_version 4 is not one this reader knows \(1, 2, 3;"
    ):
        an.trials(path, "steps")
    for command in (("summary", path.name), ("rules", path.name), ("plot", path.name, "--lineage")):
        done = cli(tmp_path, *command)
        assert done.returncode == 2 and done.stderr.count("\n") == 1, command
        assert "format_version 4 is not one this reader knows" in done.stderr and "Traceback" not in done.stderr


def test_docs_history_md_holds_the_table_of_every_name():
    text = (REPO / "docs" / "history.md").read_text(encoding="utf-8")
    assert markdown() in text, "docs/history.md: paste the output of python -m ncs_des.history.names"
