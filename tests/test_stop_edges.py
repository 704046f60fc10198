"""The edges of a stop, what --force may delete, and the Python API (issue 25, sections 5, 7 and 10).

The signal cases are real ``ncs-des run`` subprocesses stopped at a chosen
moment: ``NCS_DES_TEST_PAUSE_AT=MOMENT:FILE`` (test-only,
:mod:`ncs_des.runs.signals`) makes the process write FILE and wait there, so
a test waits on the file, never on time.  The rest is in-process.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import ncs_des
from ncs_des.cli.main import main
from ncs_des.errors import NcsError, OutputError
from ncs_des.runs.partial import MARKER

from helpers import assert_identical

MAZE = """\
[world]
kind = "grid"
map = "maze.txt"
[learner]
population = 60
[run]
trials = 60
exploit_trials = 10
runs = 2
seed = 3
[record]
snapshot_every = 30
flush_every = 10
checkpoint_every = 20
"""
MAZE_MAP = "T.T.F\n.....\nT.T..\n"
RUN = ("run", "m.toml", "-o", "k.h5", "--no-progress")


def write_maze(folder: Path) -> Path:
    (folder / "maze.txt").write_text(MAZE_MAP, encoding="utf-8")
    (folder / "m.toml").write_text(MAZE, encoding="utf-8")
    return folder / "m.toml"


def in_process(folder: Path, *args, capsys=None) -> int:
    """``ncs-des ARGS`` in this process, in ``folder``."""
    here = os.getcwd()
    os.chdir(folder)
    try:
        return main([str(a) for a in args])
    finally:
        os.chdir(here)


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("reference")
    write_maze(folder)
    assert in_process(folder, *RUN) == 0
    return folder / "k.h5"


def paused(folder: Path, moment: str, *extra) -> tuple[subprocess.Popen, Path]:
    """``ncs-des run`` started in a session of its own, once it waits at ``moment``."""
    flag = folder / f"paused-{moment}"
    env = {**os.environ, "NCS_DES_TEST_PAUSE_AT": f"{moment}:{flag}"}
    proc = subprocess.Popen([sys.executable, "-m", "ncs_des", *RUN, *extra], cwd=folder, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)  # fmt: skip
    deadline = time.monotonic() + 120  # a bound on a failure, not a wait for a moment
    while not flag.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    assert flag.exists(), f"never reached {moment}: {proc.communicate()}"
    return proc, flag


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith(".") or p.name.endswith((".tmp", ".lock")))


# ------------------------------------------------------------ section 5: the edges of a stop
@pytest.mark.slow
def test_resume_recognises_a_history_finished_when_a_kill_came_and_cleans_up(reference, tmp_path, capsys):
    write_maze(tmp_path)
    proc, _ = paused(tmp_path, "finishing")  # k.h5 in place, the partial folder not yet removed
    os.killpg(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=30)
    out, partial = tmp_path / "k.h5", tmp_path / "k.h5.partial"
    assert out.is_file() and partial.is_dir()
    inode = out.stat().st_ino
    capsys.readouterr()
    assert in_process(tmp_path, *RUN, "--resume") == 0
    said = capsys.readouterr()
    assert said.out.strip().splitlines() == [
        "k.h5: complete already (a stop came while it was put in place); removed k.h5.partial"
    ]
    assert not partial.exists() and out.stat().st_ino == inode  # the good file kept, not rerun
    assert leftovers(tmp_path) == []
    assert_identical(out, reference)


@pytest.mark.slow
def test_resume_recognises_a_finished_history_beside_a_half_deleted_partial(reference, tmp_path, capsys):
    """As the code before issue 25 left it: the partial folder half deleted, its root file gone."""
    write_maze(tmp_path)
    proc, _ = paused(tmp_path, "finishing")
    os.killpg(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=30)
    partial = tmp_path / "k.h5.partial"
    for name in ("root.h5", "packed.json", MARKER):
        (partial / name).unlink()
    for path in sorted((partial / "runs" / "0").iterdir()):
        path.unlink()
    capsys.readouterr()
    assert in_process(tmp_path, *RUN, "--resume") == 0
    assert "complete already" in capsys.readouterr().out
    assert not partial.exists() and leftovers(tmp_path) == []
    assert_identical(tmp_path / "k.h5", reference)


@pytest.mark.slow
def test_a_signal_while_finishing_lets_it_finish_and_says_so(reference, tmp_path):
    write_maze(tmp_path)
    proc, _ = paused(tmp_path, "finishing")
    os.killpg(proc.pid, signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143
    assert one_line(err) == "ncs-des: stopped by SIGTERM: the run had finished: k.h5 is complete"
    assert not (tmp_path / "k.h5.partial").exists() and leftovers(tmp_path) == []
    assert_identical(tmp_path / "k.h5", reference)


@pytest.mark.slow
@pytest.mark.parametrize("sig, status", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_during_start_up_leaves_nothing_and_gives_the_command(tmp_path, sig, status):
    write_maze(tmp_path)
    proc, _ = paused(tmp_path, "prepare")  # the partial folder half made, under its temporary name
    assert leftovers(tmp_path) == sorted([f".k.h5.partial.{proc.pid}.tmp", "k.h5.lock"])
    os.killpg(proc.pid, sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == status
    name = signal.Signals(sig).name
    assert one_line(err) == (f"ncs-des: stopped by {name}: before the run started; nothing was written; "
                             "run again with: ncs-des run m.toml -o k.h5")  # fmt: skip
    assert leftovers(tmp_path) == [] and not (tmp_path / "k.h5.partial").exists()


@pytest.mark.slow
@pytest.mark.parametrize("sig, status", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_during_packing_keeps_the_partial_and_gives_the_resume_command(
    reference, tmp_path, sig, status, capsys
):
    write_maze(tmp_path)
    proc, _ = paused(tmp_path, "packing")  # packed.h5 written in the partial folder, not yet renamed to k.h5
    os.killpg(proc.pid, sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == status
    name = signal.Signals(sig).name
    assert one_line(err) == (f"ncs-des: stopped by {name}: every run complete, not yet packed into k.h5; "
                             "kept in k.h5.partial; resume with: ncs-des run m.toml -o k.h5 --resume")  # fmt: skip
    assert not (tmp_path / "k.h5").exists() and not (tmp_path / "k.h5.partial" / "packed.h5").exists()
    assert leftovers(tmp_path) == []
    assert in_process(tmp_path, *RUN, "--resume") == 0
    assert not (tmp_path / "k.h5.partial").exists() and leftovers(tmp_path) == []
    assert_identical(tmp_path / "k.h5", reference)


@pytest.mark.slow
def test_ctrl_c_as_a_worker_starts_stops_in_one_line(reference, tmp_path):
    write_maze(tmp_path)
    proc, _ = paused(tmp_path, "worker", "--jobs", "2")  # a worker's interpreter up, its own handlers not yet in place
    os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C: to the foreground group
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130
    line = one_line(err)
    assert line.startswith("ncs-des: stopped by SIGINT: ") and line.endswith(
        "resume with: ncs-des run m.toml -o k.h5 --jobs 2 --resume"), line
    assert in_process(tmp_path, *RUN, "--jobs", "2", "--resume") == 0
    assert_identical(tmp_path / "k.h5", reference)


# ------------------------------------------------------------ section 7: --force deletes only what ncs-des wrote
def usage_line(capsys) -> str:
    err = capsys.readouterr().err
    return one_line(err)


@pytest.mark.parametrize("flag", ["--force", "--resume"])
def test_a_folder_ncs_des_did_not_write_is_refused_and_kept(tmp_path, capsys, flag):
    write_maze(tmp_path)
    folder = tmp_path / "k.h5.partial"
    folder.mkdir()
    (folder / "notes.txt").write_text("mine\n")
    (folder / "runs").mkdir()
    capsys.readouterr()
    assert in_process(tmp_path, *RUN, flag) == 2
    assert usage_line(capsys) == (f"ncs-des: error: {Path('k.h5.partial')}: is not a partial history ncs-des wrote "
                                  f"(no {MARKER}, and it holds notes.txt); "
                                  "remove it yourself or choose another -o")  # fmt: skip
    assert (folder / "notes.txt").read_text() == "mine\n"


def test_a_partial_folder_holding_the_scenario_is_refused_even_with_the_marker(tmp_path, capsys):
    folder = tmp_path / "k.h5.partial"
    folder.mkdir()
    write_maze(folder)
    (folder / MARKER).write_text("{}")
    capsys.readouterr()
    assert in_process(folder, "run", "m.toml", "-o", "../k.h5", "--force", "--no-progress") == 2
    line = usage_line(capsys)
    assert "an input of this run; ncs-des does not discard it" in line, line
    assert sorted(p.name for p in folder.iterdir()) == sorted([MARKER, "m.toml", "maze.txt"])


@pytest.mark.parametrize("flag", ["--force", "--resume"])
def test_a_symlinked_partial_is_refused_and_its_target_kept(tmp_path, capsys, flag):
    write_maze(tmp_path)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "keep.txt").write_text("x")
    (tmp_path / "k.h5.partial").symlink_to(elsewhere, target_is_directory=True)
    capsys.readouterr()
    assert in_process(tmp_path, *RUN, flag) == 2
    assert "is not a partial history ncs-des wrote but a symbolic link" in usage_line(capsys)
    assert (elsewhere / "keep.txt").exists() and (tmp_path / "k.h5.partial").is_symlink()


def test_a_file_named_like_the_partial_is_refused(tmp_path, capsys):
    write_maze(tmp_path)
    (tmp_path / "k.h5.partial").write_text("not a folder")
    capsys.readouterr()
    assert in_process(tmp_path, *RUN, "--force") == 2
    assert "(it is not a folder)" in usage_line(capsys)
    assert (tmp_path / "k.h5.partial").read_text() == "not a folder"


def test_a_partial_from_before_the_marker_is_still_resumed_and_a_marked_one_discarded(reference, tmp_path, monkeypatch):
    from ncs_des.runs.runner import prepare

    write_maze(tmp_path)
    monkeypatch.chdir(tmp_path)
    scenario = Path("m.toml")  # as the command line names it (the root records the input's path)
    partial = prepare(tmp_path / "k.h5", ncs_des.load_scenario(scenario), force=False, resume=False)
    assert (partial / MARKER).is_file()
    assert in_process(tmp_path, *RUN) == 2  # neither flag: refused as before
    (partial / MARKER).unlink()  # as written before issue 25: root file and runs/ only
    assert in_process(tmp_path, *RUN, "--resume") == 0
    assert_identical(tmp_path / "k.h5", reference)
    partial = prepare(tmp_path / "j.h5", ncs_des.load_scenario(scenario), force=False, resume=False)
    (partial / "runs" / "0").mkdir(parents=True)
    assert in_process(tmp_path, "run", "m.toml", "-o", "j.h5", "--force", "--no-progress") == 0
    assert not partial.exists()


# ------------------------------------------------------------ section 10: the Python API
def test_resume_with_nothing_to_resume_is_refused_in_one_line(tmp_path, capsys):
    write_maze(tmp_path)
    capsys.readouterr()
    assert in_process(tmp_path, *RUN, "--resume") == 2
    assert usage_line(capsys) == ("ncs-des: error: k.h5: nothing to resume (neither k.h5.partial nor k.h5 is there); "
                                  "run without --resume")  # fmt: skip
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.toml", "maze.txt"]
    with pytest.raises(OutputError, match=r"nothing to resume .*; run without resume=True$"):
        ncs_des.run(ncs_des.load_scenario(tmp_path / "m.toml"), tmp_path / "k.h5", resume=True)


@pytest.mark.slow
@pytest.mark.parametrize("progress", [None, False, True, "callable"])
def test_every_documented_parameter_of_run_works(reference, tmp_path, capfd, progress):
    scenario = write_maze(tmp_path)
    loaded = ncs_des.load_scenario(scenario)
    seen = []
    given = seen.append if progress == "callable" else progress
    path = ncs_des.run(loaded, str(tmp_path / "k.h5"), jobs=2, progress=given)
    assert path == tmp_path / "k.h5" and not (tmp_path / "k.h5.partial").exists()
    assert_identical(path, reference)
    err = capfd.readouterr().err
    assert "Traceback" not in err and "BrokenPipe" not in err
    assert ("trial" in err) == (progress is True)
    if progress == "callable":
        assert sum(seen) == 2 * 60
    with pytest.raises(OutputError) as refused:
        ncs_des.run(loaded, tmp_path / "k.h5")
    assert "force=True" in str(refused.value) and "--" not in str(refused.value)
    ncs_des.run(loaded, tmp_path / "k.h5", force=True)
    assert_identical(tmp_path / "k.h5", reference)


@pytest.mark.slow
def test_resume_through_the_api_continues_a_stopped_run(reference, tmp_path):
    write_maze(tmp_path)
    loaded = ncs_des.load_scenario(tmp_path / "m.toml")

    def stop_after_first(n):  # a Ctrl-C at the first progress report
        os.kill(os.getpid(), signal.SIGINT)

    with pytest.raises(ncs_des.runs.signals.Interrupted, match="kept in"):
        ncs_des.run(loaded, tmp_path / "k.h5", progress=stop_after_first)
    assert (tmp_path / "k.h5.partial").is_dir()
    assert ncs_des.run(loaded, tmp_path / "k.h5", resume=True) == tmp_path / "k.h5"
    assert_identical(tmp_path / "k.h5", reference)


@pytest.mark.parametrize("kwargs, expected", [
    ({"jobs": 0}, "jobs: expected a whole number, 1 or more, got 0"),
    ({"jobs": True}, "jobs: expected a whole number, 1 or more, got True"),
    ({"progress": 3}, "progress: expected None, True, False or a callable"),
    ({"force": "yes"}, "force: expected True or False"),
    ({"force": True, "resume": True}, "force=True discards what resume=True would continue"),
])  # fmt: skip
def test_bad_arguments_of_run_speak_python_and_write_nothing(tmp_path, kwargs, expected):
    write_maze(tmp_path)
    loaded = ncs_des.load_scenario(tmp_path / "m.toml")
    with pytest.raises(NcsError) as exc:
        ncs_des.run(loaded, tmp_path / "k.h5", **kwargs)
    assert expected in str(exc.value) and " --" not in str(exc.value), str(exc.value)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.toml", "maze.txt"]


@pytest.mark.slow
def test_sigterm_stops_a_dask_sweep_in_one_line_without_dask_logs(tmp_path):
    pytest.importorskip("distributed")
    sys.path.insert(0, str(Path(__file__).parent))
    from test_studies import STUDY, write_study

    write_study(tmp_path, STUDY.replace('"run.trials" = 80', '"run.trials" = 400'))
    proc = subprocess.Popen([sys.executable, "-m", "ncs_des", "sweep", "study.toml", "-o", "out",
                             "--dask", "--jobs", "2", "--no-progress"],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)  # fmt: skip
    deadline = time.monotonic() + 120  # a bound on a failure
    while not (tmp_path / "out" / "index.csv").is_file() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)  # the cluster up, the tasks being submitted
    os.killpg(proc.pid, signal.SIGTERM)  # as a batch scheduler: the client, the nannies' worker processes
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143
    line = one_line(err)
    assert line.startswith("ncs-des: stopped by SIGTERM: ") and line.endswith(
        "resume with: ncs-des sweep study.toml -o out --jobs 2 --dask"), line
    assert "distributed" not in err
