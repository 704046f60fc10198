"""Run metadata: what every history records of the code, machine, times and command that wrote it."""

from __future__ import annotations

import json
import shutil
import socket
import subprocess
import sys
from datetime import datetime
from pathlib import Path
from unittest import mock

import h5py
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ncs_des import analysis as an
from ncs_des.errors import HistoryError
from ncs_des.history import metadata as md

from helpers import cli

REPO = Path(__file__).resolve().parents[1]
WOODS1 = REPO / "scenarios" / "woods1.toml"
TINY = ["--set", "run.trials=20", "--set", "run.exploit_trials=5", "--set", "learner.population=50",
        "--set", "run.runs=2", "--no-progress"]  # fmt: skip
KEYS = {"version", "git_commit", "git_dirty", "python", "numpy", "h5py", "pymunk", "cpus", "started", "finished",
        "command"}  # fmt: skip
ARGV = ["ncs-des", "run", "woods1.toml", "-o", "w.h5"]


def _git(*args, cwd=REPO) -> str:
    return subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, timeout=30, check=True).stdout


def _run(folder: Path, name: str, *sets: str) -> Path:
    with mock.patch.object(sys, "argv", ARGV):  # in this process: the command line as a process would have it
        proc = cli(folder, "run", WOODS1, "-o", name, *TINY, *sets)
    assert proc.returncode == 0, proc.stderr
    return folder / name


@pytest.fixture(scope="module")
def history(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("meta"), "w.h5")


def _time(text: str) -> datetime:
    t = datetime.fromisoformat(text)
    assert t.utcoffset() is not None and t.utcoffset().total_seconds() == 0
    return t


def test_every_history_records_the_keys_with_their_types(history):
    meta = an.metadata(history)
    assert set(meta) == KEYS  # no host unless asked for
    import h5py as h5
    import numpy as np
    import pymunk

    from ncs_des.version import __version__

    assert meta["version"] == __version__
    assert meta["python"] == ".".join(map(str, sys.version_info[:3]))
    assert (meta["numpy"], meta["h5py"], meta["pymunk"]) == (np.__version__, h5.__version__, pymunk.version)
    assert isinstance(meta["cpus"], int) and meta["cpus"] >= 1
    assert meta["command"] == ARGV
    assert _time(meta["started"]) <= _time(meta["finished"])
    with h5py.File(history, "r") as f:
        assert json.loads(f.attrs["metadata"]) == meta  # data in the file, not computed by the reader
        runs = [dict(f[f"runs/{i}"].attrs) for i in range(2)]
    assert meta["started"] == min(r["started"] for r in runs)  # the first run's start, the last run's end
    assert meta["finished"] == max(r["finished"] for r in runs)
    for r in runs:
        assert _time(r["started"]) <= _time(r["finished"])


def test_the_git_commit_is_this_checkouts_head(history):
    if shutil.which("git") is None or not (REPO / ".git").exists():
        pytest.skip("not run from a git checkout")
    meta = an.metadata(history)
    assert meta["git_commit"] == _git("rev-parse", "HEAD").strip()
    assert meta["git_dirty"] is bool(_git("status", "--porcelain", "--untracked-files=no").strip())


def _checkout(folder: Path) -> Path:
    """A git repository holding a committed ``ncs_des/__init__.py``: its package folder."""
    package = folder / "ncs_des"
    package.mkdir(parents=True)
    (package / "__init__.py").write_text("x = 1\n")
    _git("init", "-q", cwd=folder)
    _git("add", "-A", cwd=folder)
    _git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "one", cwd=folder)
    return package


def test_the_dirty_flag_follows_tracked_changes_not_untracked_files(tmp_path):
    if shutil.which("git") is None or not (REPO / ".git").exists():
        pytest.skip("not run from a git checkout")
    clone = tmp_path / "clone"
    _git("clone", "-q", str(REPO), str(clone), cwd=tmp_path)  # a clone of this checkout, at its HEAD
    package = clone / "ncs_des"
    assert md.git_state(package) == (_git("rev-parse", "HEAD").strip(), False)
    (package / "new.py").write_text("y = 2\n")  # untracked: as git describe --dirty, not dirty
    assert md.git_state(package)[1] is False
    with (package / "version.py").open("a") as f:  # a tracked file changed
        f.write("# changed\n")
    assert md.git_state(package) == (_git("rev-parse", "HEAD").strip(), True)
    _git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qam", "changed", cwd=clone)
    commit = _git("rev-parse", "HEAD", cwd=clone).strip()
    assert commit != _git("rev-parse", "HEAD").strip() and md.git_state(package) == (commit, False)


def test_no_checkout_or_no_git_gives_none_and_the_run_goes_on(tmp_path, monkeypatch):
    installed = tmp_path / "site" / "ncs_des"  # an installed copy: no repository
    installed.mkdir(parents=True)
    assert md.git_state(installed) == (None, None)
    if shutil.which("git") is not None:
        other = tmp_path / "other"  # a repository around it that does not track it at its top
        package = _checkout(other)
        (other / "sub" / "ncs_des").mkdir(parents=True)
        assert md.git_state(other / "sub" / "ncs_des") == (None, None)
        assert md.git_state(package) != (None, None)
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))  # git missing
    assert md.git_state(md.PACKAGE_DIR) == (None, None)
    md.checkout_state.cache_clear()  # this process's state, taken again: without git
    try:
        meta = md.collect()
        assert md.checkout_state.cache_info().currsize == 1  # taken once, and kept
        assert md.collect()["git_commit"] is None
    finally:
        md.checkout_state.cache_clear()  # the later tests' histories: taken again, with git
    assert meta["git_commit"] is None and meta["git_dirty"] is None and meta["finished"] is None


def test_the_checkout_state_is_taken_once_per_process(monkeypatch):
    """collect() asks git once in a process (the code it runs is the code it
    imported); git_state() asks every time."""
    calls = []
    real = md.git_state
    monkeypatch.setattr(md, "git_state", lambda *a: calls.append(a) or real(*a))
    md.checkout_state.cache_clear()
    try:
        first = md.collect()
        assert len(calls) == 1
        assert [(m["git_commit"], m["git_dirty"]) for m in (md.collect(), md.collect())] == [
            (first["git_commit"], first["git_dirty"])] * 2
        assert len(calls) == 1
        assert md.git_state() == (first["git_commit"], first["git_dirty"]) and len(calls) == 2
    finally:
        md.checkout_state.cache_clear()


def test_the_host_is_recorded_only_with_record_host(history, tmp_path):
    assert "host" not in an.metadata(history)
    meta = an.metadata(_run(tmp_path, "h.h5", "--set", "record.host=true"))
    assert meta["host"] == socket.gethostname()
    assert set(meta) == KEYS | {"host"}


def test_summary_prints_the_metadata_in_one_line(history):
    proc = cli(history.parent, "summary", history.name)
    assert proc.returncode == 0, proc.stderr
    lines = [line for line in proc.stdout.splitlines() if line.startswith("metadata: ")]
    assert len(lines) == 1
    meta = an.metadata(history)
    line = lines[0]
    assert f"ncs-des {meta['version']}" in line and f"Python {meta['python']}" in line
    assert f"{meta['started']} .. {meta['finished']}" in line and line.endswith("command: " + " ".join(ARGV))
    if meta["git_commit"]:
        assert f"git {meta['git_commit'][:12]}" in line


def test_one_line_by_hand():
    meta = {"version": "1.0", "git_commit": "0123456789abcdef", "git_dirty": True, "python": "3.11.7",
            "numpy": "2.0", "h5py": "3.1", "pymunk": None, "cpus": 4, "started": "a", "finished": None,
            "command": ["ncs-des", "run", "x.toml"], "host": "box"}  # fmt: skip
    assert md.one_line(meta) == ("metadata: ncs-des 1.0 (git 0123456789ab, dirty); Python 3.11.7; numpy 2.0; "
                                 "h5py 3.1; pymunk ?; 4 CPUs; host box; a .. ?; command: ncs-des run x.toml")


def test_a_history_written_before_the_metadata_gives_none_but_its_versions(history, tmp_path):
    old = tmp_path / "old.h5"
    shutil.copy(history, old)
    with h5py.File(old, "r+") as f:
        del f.attrs["metadata"]
        versions = json.loads(f.attrs["versions"])
    meta = an.metadata(old)
    assert set(meta) == KEYS
    assert meta["version"] == versions["ncs-des"] and meta["numpy"] == versions["numpy"]
    assert [k for k, v in meta.items() if v is not None] == ["version", "python", "numpy", "h5py", "pymunk"]
    proc = cli(tmp_path, "summary", "old.h5")
    assert proc.returncode == 0 and "; ? .. ?" in proc.stdout  # the times unknown


@pytest.mark.parametrize(("text", "expected"), [
    ("{", "is not valid JSON"),
    ("[1]", "is JSON but not an object"),
    ('{"cpus": "two"}', "cpus is \"two\", expected int or null"),
    ('{"cpus": true}', "cpus is true, expected int or null"),
    ('{"command": ["a", 1]}', "command is [\"a\", 1], expected a list of text or null"),
    ('{"started": "yesterday"}', "started is \"yesterday\", expected a UTC time in ISO 8601"),
    ('{"host": 3}', "host is 3, expected str or null"),
])  # fmt: skip
def test_a_bad_metadata_attribute_is_one_line(history, tmp_path, text, expected):
    bad = tmp_path / "bad.h5"
    shutil.copy(history, bad)
    with h5py.File(bad, "r+") as f:
        f.attrs["metadata"] = text
    with pytest.raises(HistoryError) as err:
        an.metadata(bad)
    message = str(err.value)
    assert "\n" not in message and message.startswith(f"{bad}: root attribute metadata") and expected in message
    with pytest.raises(HistoryError, match="root attribute metadata"):  # refused when opened, whatever is read
        an.run_indices(bad)


def test_the_history_times_are_the_first_start_and_the_last_end():
    meta = {"started": "2026-01-01T00:00:00.000+00:00", "finished": None}
    runs = [{"started": "2026-01-01T00:00:02.000+00:00", "finished": "2026-01-01T00:00:09.000+00:00", "complete": 1},
            {"started": "2026-01-01T00:00:01.000+00:00", "finished": "2026-01-01T00:00:05.000+00:00", "complete": 1}]
    done = md.completed(meta, runs, 2)
    assert (done["started"], done["finished"]) == ("2026-01-01T00:00:01.000+00:00", "2026-01-01T00:00:09.000+00:00")
    assert md.completed(meta, runs, 3)["finished"] is None  # a run not begun
    assert md.completed(meta, [runs[0], {"started": runs[1]["started"], "complete": 0}], 2)["finished"] is None
    assert md.completed(meta, [], 2) == meta  # no run begun: the time the history was prepared


def test_a_partial_history_has_no_finish_yet(tmp_path):
    from ncs_des.runs.keeper import record_run
    from ncs_des.runs.prepare import prepare

    from conftest import make_loaded

    loaded = make_loaded(run={"runs": 2})
    partial = prepare(tmp_path / "p.h5", loaded, force=False, resume=False)
    assert partial is not None
    assert an.metadata(partial)["finished"] is None
    assert record_run(loaded, 0, partial)
    meta = an.metadata(partial)
    assert meta["finished"] is None and _time(meta["started"])  # run 1 not yet done
    assert record_run(loaded, 1, partial)
    assert _time(an.metadata(partial)["finished"]) >= _time(meta["started"])


@pytest.mark.slow
def test_a_sweep_points_history_has_it_too(tmp_path):
    (tmp_path / "study.toml").write_text(f"""\
scenario = "{WOODS1}"
replicates = 2
[set]
"run.trials" = 20
"run.exploit_trials" = 5
"learner.population" = 50
"record.host" = true
[grid]
"learner.tau" = [0.05, 0.1]
""", encoding="utf-8")
    argv = ["ncs-des", "sweep", "study.toml", "-o", "out"]
    with mock.patch.object(sys, "argv", argv):
        proc = cli(tmp_path, "sweep", "study.toml", "-o", "out", "--no-progress")
    assert proc.returncode == 0, proc.stderr
    for point in ("point-000.h5", "point-001.h5"):
        meta = an.metadata(tmp_path / "out" / point)
        assert set(meta) == KEYS | {"host"} and meta["command"] == argv and meta["host"] == socket.gethostname()
        assert _time(meta["started"]) <= _time(meta["finished"])


@settings(max_examples=200, deadline=None)
@given(st.recursive(st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=30),
                    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(
                        st.sampled_from([*KEYS, "host", "other"]), inner, max_size=6), max_leaves=12))
def test_parsing_any_json_gives_the_keys_or_one_line(value):
    try:
        meta = md.parse(json.dumps(value), "x.h5: root attribute metadata")
    except HistoryError as exc:
        assert "\n" not in str(exc) and str(exc).startswith("x.h5: root attribute metadata")
        return
    assert isinstance(value, dict) and set(KEYS) <= set(meta) <= set(KEYS) | {"host"}
    assert all(meta[k] == value.get(k) for k in meta)
