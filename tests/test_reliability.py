"""Nothing lost: kills, signals, concurrent writers, resuming.

Every run here is a real ``ncs-des run`` subprocess in a session of its own,
so that a signal can go to its whole process group (as a terminal's Ctrl-C or
a batch scheduler's SIGTERM does) and the test can check that no process of
the group outlives it; the workers run in process groups of their own (a
Ctrl-C is the parent's to pass on), so they are found as its children.  The reference for "bit for bit" is the same run,
uninterrupted.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

import ncs_des
from ncs_des import analysis

from helpers import assert_identical, assert_usage_error, cli

pytestmark = pytest.mark.slow  # real run processes, killed and signalled

MAZE = """\
[world]
kind = "grid"
map = "maze.txt"
[learner]
population = 150
[run]
trials = 1200
exploit_trials = 100
runs = 3
seed = 5
[record]
snapshot_every = 300
flush_every = 40
checkpoint_every = 120
"""
MAZE_MAP = "T.T.F\n.....\nT.T..\n.....\n"

ARENA = """\
[world]
kind = "arena"
[learner]
population = 80
hidden = 2
hidden_max = 3
mu_init = [0.0, 0.01]
[learner.plugins]
representation = "rbf"
match = "any_positive"
cover = "centred_random"
reinforce = "tncs_semi_markov"
discover = "tncs_trial_end_ga"
constructivism = "self_adaptive_constructivism"
[params.rbf]
centre_init = [0.0, 5.0]
spread_init = [0.5, 1.5]
bias = false
[params.any_positive]
threshold = 0.1
[run]
trials = 36
exploit_trials = 0
runs = 2
seed = 2
[record]
snapshot_every = 12
flush_every = 2
checkpoint_every = 3
trajectory_every = 5
actions_every = 4
"""

QUIET = ("--no-progress",)


def write_maze(folder: Path) -> Path:
    (folder / "maze.txt").write_text(MAZE_MAP, encoding="utf-8")
    (folder / "m.toml").write_text(MAZE, encoding="utf-8")
    return folder / "m.toml"


def write_arena(folder: Path) -> Path:
    (folder / "a.toml").write_text(ARENA, encoding="utf-8")
    return folder / "a.toml"


def start(cwd: Path, *args, pause: str | None = None) -> subprocess.Popen:
    """``ncs-des ARGS`` in a session of its own; ``pause``: ``MOMENT:FILE`` for
    the test-only ``NCS_DES_TEST_PAUSE_AT`` (ncs_des.runs.signals)."""
    env = {**os.environ, "NCS_DES_TEST_PAUSE_AT": pause} if pause else None
    return subprocess.Popen(
        [sys.executable, "-m", "ncs_des", *map(str, args)],
        cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True, env=env,
    )  # fmt: skip


def wait_for_file(path: Path, proc, timeout: float = 120) -> None:
    """Until ``path`` exists (a state, not a time; ``timeout`` only bounds a failure)."""
    deadline = time.monotonic() + timeout
    while not path.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    assert path.exists(), proc.communicate()


def group_members(pgid: int) -> list[int]:
    """Live (not zombie) processes of process group ``pgid``."""
    members = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2 :].split()
        if fields[0] != "Z" and int(fields[2]) == pgid:
            members.append(int(entry.name))
    return members


def children(pid: int) -> list[int]:
    """Live (not zombie) processes whose parent is ``pid`` (workers run in process groups of their own)."""
    found = []
    for entry in Path("/proc").iterdir():
        try:
            stat = (entry / "stat").read_text() if entry.name.isdigit() else ""
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2 :].split() if stat else []
        if fields and fields[0] != "Z" and int(fields[1]) == pid:
            found.append(int(entry.name))
    return found


def alive(pids) -> list[int]:
    """Those of ``pids`` still running (not gone, not zombies)."""
    found = []
    for pid in pids:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except (OSError, IndexError):
            continue
        if state != "Z":
            found.append(pid)
    return found


def assert_readable_prefix(partial: Path, reference: Path) -> int:
    """The partial history reads as a history whose every run holds a prefix of
    the reference's trials; returns the trials it holds in all."""
    total = 0
    for run in analysis.run_indices(partial):
        for name in ("steps", "reward", "mean_mu", "duration"):
            got = analysis.trials(partial, name, [run])[0]
            want = analysis.trials(reference, name, [run])[0]
            assert np.array_equal(got, want[: len(got)]), (run, name)
        total += len(analysis.trials(partial, "steps", [run])[0])
    return total


def reference(folder: Path, write) -> Path:
    """An uninterrupted run of the scenario ``write(folder)`` writes."""
    scenario = write(folder)
    proc = cli(folder, "run", scenario.name, "-o", "ref.h5", *QUIET)
    assert proc.returncode == 0, proc.stderr
    return folder / "ref.h5"


@pytest.fixture(scope="module")
def maze(tmp_path_factory):
    return reference(tmp_path_factory.mktemp("maze-reference"), write_maze)


@pytest.fixture(scope="module")
def arena(tmp_path_factory):
    return reference(tmp_path_factory.mktemp("arena-reference"), write_arena)


def lock_pid(folder: Path) -> str | None:
    """The pid the lock file names (read without taking the lock)."""
    try:
        return (folder / "k.h5.lock").read_text().split("\n")[0].strip()
    except OSError:
        return None


def wait_for_a_segment(folder: Path, proc, timeout: float = 60) -> None:
    """Until the run has flushed trials (it is past its start, however busy the machine), then a moment more."""
    deadline = time.monotonic() + timeout
    while not list(folder.glob("k.h5.partial/runs/*/seg-*")) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(0.3)


def kill_and_resume(folder: Path, scenario: str, reference: Path, jobs: int, delays) -> list[int]:
    """SIGKILL the run's whole group after each delay, resuming in between;
    check the partial history each time; resume to the end and compare.  A
    delay counts from the moment the run holds the output's lock (past the
    interpreter's start, which a busy machine stretches); the last one from
    the run's first new flushed segment (and a tenth as long), so that one
    kill at least finds flushed trials however slowly the workers start."""
    kept, started = [], []
    args = ("run", scenario, "-o", "k.h5", "--jobs", jobs, *QUIET)
    for n, delay in enumerate(delays):
        segments = len(list(folder.glob("k.h5.partial/runs/*/seg-*")))
        proc = start(folder, *args, *(["--resume"] if n else []))
        started.append(proc.pid)
        deadline = time.monotonic() + 60
        while lock_pid(folder) != str(proc.pid) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        while n == len(delays) - 1 and len(list(folder.glob("k.h5.partial/runs/*/seg-*"))) <= segments \
                and proc.poll() is None and time.monotonic() < deadline:  # fmt: skip
            time.sleep(0.01)
        time.sleep(delay if n < len(delays) - 1 else delay / 10)
        if proc.poll() is None:  # (a run that has ended, and been reaped by poll, has no group left to kill)
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
        proc.communicate()
        if (folder / "k.h5").exists():  # it finished before the kill
            break
        if not (folder / "k.h5.partial").exists() and not any(kept):  # killed while starting: nothing written yet
            # at most the folders these runs were making when killed (a kill inside the next run's clean-up of an
            # earlier one's leaves that too); the next run that gets under the lock removes them
            left = {p.name for p in folder.iterdir() if p.name.startswith(".k.h5")}
            assert left <= {f".k.h5.partial.{pid}.tmp" for pid in started}, left
            kept.append(0)
            continue
        kept.append(assert_readable_prefix(folder / "k.h5.partial", reference))
    proc = cli(folder, *args, "--resume")
    assert proc.returncode == 0, proc.stderr
    assert not (folder / "k.h5.partial").exists() and not (folder / "k.h5.lock").exists()
    assert not [p.name for p in folder.iterdir() if p.name.startswith(".k.h5")]  # nothing left behind
    assert_identical(folder / "k.h5", reference)
    return kept


@pytest.mark.parametrize("jobs", [1, 2])
def test_sigkill_at_random_moments_then_resume_is_bit_identical_maze(maze, tmp_path, jobs):
    write_maze(tmp_path)
    delays = np.random.default_rng(jobs).uniform(0.5, 2.5, 3)
    kept = kill_and_resume(tmp_path, "m.toml", maze, jobs, delays)
    assert kept and max(kept) > 0  # the kills found flushed trials to read


@pytest.mark.parametrize("jobs", [1, 2])
def test_sigkill_at_random_moments_then_resume_is_bit_identical_arena(arena, tmp_path, jobs):
    write_arena(tmp_path)
    delays = np.random.default_rng(10 + jobs).uniform(0.5, 2.0, 2)
    kept = kill_and_resume(tmp_path, "a.toml", arena, jobs, delays)
    assert kept


def test_workers_die_with_their_parent(tmp_path):
    """A SIGKILL of the main process alone (not its group) takes its workers
    with it: none goes on writing beside the next --resume."""
    write_maze(tmp_path)
    proc = start(tmp_path, "run", "m.toml", "-o", "k.h5", "--jobs", 2, "--set", "run.trials=100000", *QUIET)
    wait_for_a_segment(tmp_path, proc)
    workers = children(proc.pid)
    assert len(workers) == 2
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=30)
    deadline = time.monotonic() + 1
    while alive(workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert alive(workers) == []
    files = sorted((p, p.stat().st_mtime_ns) for p in (tmp_path / "k.h5.partial").rglob("*"))
    time.sleep(1.0)
    assert sorted((p, p.stat().st_mtime_ns) for p in (tmp_path / "k.h5.partial").rglob("*")) == files  # nobody writes


@pytest.mark.parametrize("sig, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
@pytest.mark.parametrize("jobs, to", [(1, "group"), (2, "group"), (2, "main")])
def test_a_signal_stops_gracefully_in_one_line_with_nothing_left_running(maze, tmp_path, jobs, sig, status, to):
    write_maze(tmp_path)
    proc = start(tmp_path, "run", "m.toml", "-o", "k.h5", "--jobs", jobs, *QUIET)
    wait_for_a_segment(tmp_path, proc)
    workers = children(proc.pid)
    # to the group, as a terminal or a scheduler sends it; or to the main pid only (`kill PID`)
    (os.killpg if to == "group" else os.kill)(proc.pid, sig)
    sent = time.monotonic()
    out, err = proc.communicate(timeout=30)
    took = time.monotonic() - sent
    assert proc.returncode == status, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    name = signal.Signals(sig).name
    assert lines[0].startswith(f"ncs-des: stopped by {name}: ") and "k.h5.partial" in lines[0], lines[0]
    assert lines[0].endswith("--resume"), lines[0]
    assert took < 5, f"took {took:.1f} s to stop"
    deadline = time.monotonic() + 5
    while (group_members(proc.pid) or alive(workers)) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert group_members(proc.pid) == [] and alive(workers) == []
    kept = assert_readable_prefix(tmp_path / "k.h5.partial", maze)
    assert kept > 0
    assert not (tmp_path / "k.h5.lock").exists()
    command = lines[0].split("resume with: ")[1].split()
    proc = cli(tmp_path, *command[1:])
    assert proc.returncode == 0, proc.stderr
    assert_identical(tmp_path / "k.h5", maze)


def test_a_second_ctrl_c_stops_at_once_and_leaves_readable_files(maze, tmp_path):
    write_maze(tmp_path)
    (tmp_path / "m.toml").write_text(MAZE.replace("checkpoint_every = 120", "checkpoint_every = 0"), encoding="utf-8")
    proc = start(tmp_path, "run", "m.toml", "-o", "k.h5", *QUIET)
    wait_for_a_segment(tmp_path, proc)
    os.killpg(proc.pid, signal.SIGINT)
    os.killpg(proc.pid, signal.SIGINT)
    out, err = proc.communicate(timeout=10)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert assert_readable_prefix(tmp_path / "k.h5.partial", maze) > 0


def test_a_second_writer_is_refused_while_the_first_finishes_intact(maze, tmp_path):
    write_maze(tmp_path)
    paused = tmp_path / "paused"
    first = start(tmp_path, "run", "m.toml", "-o", "k.h5", *QUIET, pause=f"prepare:{paused}")
    wait_for_file(paused, first)  # the first holds the lock, and waits until the file is removed
    for extra in ([], ["--force"], ["--resume"]):
        line = assert_usage_error(cli(tmp_path, "run", "m.toml", "-o", "k.h5", *QUIET, *extra))
        assert line == (
            f"ncs-des: error: k.h5: another ncs-des run (pid {first.pid}) is writing this history; "
            "wait for it to finish, or choose another -o"
        )
    paused.unlink()
    out, err = first.communicate(timeout=120)
    assert first.returncode == 0, err
    assert_identical(tmp_path / "k.h5", maze)


def test_a_stale_lock_is_taken_over(maze, tmp_path):
    write_maze(tmp_path)
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (tmp_path / "k.h5.lock").write_text(f"{dead.pid}\n")
    proc = cli(tmp_path, "run", "m.toml", "-o", "k.h5", *QUIET)
    assert proc.returncode == 0, proc.stderr
    assert (
        f"ncs-des: note: took over the lock of k.h5 left by pid {dead.pid}, which is no longer running" in proc.stderr
    )
    assert_identical(tmp_path / "k.h5", maze)
    assert not (tmp_path / "k.h5.lock").exists()


@pytest.mark.parametrize("out", ["m.toml", "maze.txt", "sub/../m.toml"])
def test_output_onto_an_input_is_refused(tmp_path, out):
    scenario = write_maze(tmp_path)
    (tmp_path / "sub").mkdir()
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()}
    line = assert_usage_error(cli(tmp_path, "run", scenario.name, "-o", out, "--force", *QUIET))
    assert "an input of this run" in line and "choose another -o" in line
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()} == before


def test_a_kill_while_packing_leaves_the_partial_and_resume_packs_it(tmp_path):
    write_maze(tmp_path)
    big = (MAZE.replace("population = 150", "population = 1500").replace("trials = 1200", "trials = 160")
           .replace("snapshot_every = 300", "snapshot_every = 4").replace("exploit_trials = 100", "exploit_trials = 0"))
    (tmp_path / "m.toml").write_text(big, encoding="utf-8")
    paused = tmp_path / "paused"
    proc = start(tmp_path, "run", "m.toml", "-o", "k.h5", "--runs", 1, *QUIET, pause=f"packing:{paused}")
    wait_for_file(paused, proc)  # packed into k.h5.partial/packed.h5, not yet renamed to k.h5
    os.killpg(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=30)
    assert not (tmp_path / "k.h5").exists()
    partial = tmp_path / "k.h5.partial"
    assert analysis.summary(partial)["complete_runs"] == 1  # everything is there, unpacked
    proc = cli(tmp_path, "run", "m.toml", "-o", "k.h5", "--runs", 1, "--resume", *QUIET)
    assert proc.returncode == 0, proc.stderr
    assert not partial.exists()
    assert not [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    assert analysis.trials(tmp_path / "k.h5", "steps").shape == (1, 160)


def edit_root(folder: Path, attr: str, change) -> None:
    """Change attribute ``attr`` of the partial history's root file (JSON attributes decoded)."""
    with h5py.File(folder / "k.h5.partial" / "root.h5", "r+") as f:
        value = f.attrs[attr]
        decoded = json.loads(value) if isinstance(value, str) else value
        changed = change(decoded)
        f.attrs[attr] = json.dumps(changed) if isinstance(value, str) else changed


def stopped(folder: Path) -> None:
    """Leave a partial history of the maze scenario, stopped by SIGTERM."""
    proc = start(folder, "run", "m.toml", "-o", "k.h5", *QUIET)
    wait_for_a_segment(folder, proc)  # past the start: its handlers are in place
    os.killpg(proc.pid, signal.SIGTERM)
    proc.communicate(timeout=30)
    assert proc.returncode == 143


@pytest.mark.parametrize(
    "change, expected",
    [
        (lambda d: (d / "m.toml").write_text(MAZE.replace("seed = 5", "seed = 6")),
         "k.h5.partial: cannot resume: the scenario m.toml differs from the one it ran "
         "(line 10 is 'seed = 6' here, 'seed = 5' there)"),
        (lambda d: (d / "maze.txt").write_text(MAZE_MAP.replace("F", ".", 1) + "F....\n"),
         "k.h5.partial: cannot resume: the input maze.txt has changed since it started"),
        ("--set=learner.beta=0.5",
         "k.h5.partial: cannot resume: the --set values differ: ['learner.beta=0.5'] here, [] there"),
        (lambda d: edit_root(d, "versions", lambda v: {**v, "numpy": "0.9"}),
         f"k.h5.partial: cannot resume: it ran with numpy 0.9, this is numpy {np.__version__}"),
        (lambda d: edit_root(d, "plugins", lambda v: {
            **v, "stages": {**v["stages"], "mutate": {**v["stages"]["mutate"], "version": "0.0.1"}}}),
         f"k.h5.partial: cannot resume: stage mutate was served by self_adaptive (ncs-des 0.0.1), "
         f"now it would be by self_adaptive (ncs-des {ncs_des.__version__})"),
        (lambda d: edit_root(d, "format_version", lambda v: 1),
         "k.h5.partial: cannot resume: it was written in history format 1, this is 3"),
    ],
)  # fmt: skip
def test_resume_refuses_a_different_run(tmp_path, change, expected):
    write_maze(tmp_path)
    stopped(tmp_path)
    extra = []
    if callable(change):
        change(tmp_path)
    else:
        extra = [change]
    line = assert_usage_error(cli(tmp_path, "run", "m.toml", "-o", "k.h5", "--resume", *extra, *QUIET))
    assert line == f"ncs-des: error: {expected}"


def test_files_edited_while_a_run_goes_on_change_none_of_its_replicates(maze, tmp_path):
    """With --jobs 2 each replicate is a process of its own, and the third starts
    only when one of the first two ends: it must run the scenario the history
    records, not the scenario file or map as they are by then (``maze``: the
    uninterrupted run of the unedited files)."""
    write_maze(tmp_path)
    proc = start(tmp_path, "run", "m.toml", "-o", "k.h5", "--jobs", 2, *QUIET)
    wait_for_a_segment(tmp_path, proc)  # the root is written and the first two replicates run
    (tmp_path / "m.toml").write_text(
        MAZE.replace("seed = 5", "seed = 6").replace("population = 150", "population = 90")
    )
    (tmp_path / "maze.txt").write_text(MAZE_MAP.replace("F", ".", 1) + "F....\n")
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert_identical(maze, tmp_path / "k.h5")
    assert analysis.scenario_text(tmp_path / "k.h5") == MAZE


def test_replicate_processes_run_the_parents_code_whatever_folder_they_start_in(maze, tmp_path):
    """A run started in a folder that holds another ``ncs_des`` (a second checkout,
    say) runs its replicates with the parent's code, not that folder's."""
    write_maze(tmp_path)
    (tmp_path / "ncs_des").mkdir()
    (tmp_path / "ncs_des" / "__init__.py").write_text("raise ImportError('the wrong ncs_des')\n")
    command = [
        str(Path(sys.executable).with_name("ncs-des")),
        "run",
        "m.toml",
        "-o",
        "k.h5",
        "--jobs",
        "2",
        *map(str, QUIET),
    ]
    proc = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=300)  # as a user starts it
    assert proc.returncode == 0, proc.stderr
    assert_identical(maze, tmp_path / "k.h5")


def test_without_resume_a_partial_history_is_not_touched(tmp_path):
    write_maze(tmp_path)
    stopped(tmp_path)
    line = assert_usage_error(cli(tmp_path, "run", "m.toml", "-o", "k.h5", *QUIET))
    assert line == (
        "ncs-des: error: k.h5.partial: a partial history from an unfinished run is there; "
        "pass --resume to continue it or --force to discard it"
    )


# ------------------------------------------------ resuming, in this process
def in_process_history(folder: Path, scenario: Path, stops=()) -> Path:
    """Record run 0 of ``scenario`` into a partial folder, stopping after each
    trial count in ``stops`` and resuming from the checkpoint each time;
    return the packed history."""
    from ncs_des.config.loading import load
    from ncs_des.history.assemble import pack
    from ncs_des.history.segments import write_root
    from ncs_des.runs.keeper import record_run

    loaded = load(scenario, ["run.runs=1"])
    partial = folder / "x.h5.partial"
    partial.mkdir()
    write_root(partial, loaded, 1)
    for stop_at in stops:
        calls = []
        done = record_run(
            loaded,
            0,
            partial,
            stop_requested=lambda calls=calls, stop_at=stop_at: calls.append(1) or len(calls) >= stop_at,
        )
        assert not done
    assert record_run(loaded, 0, partial)
    return pack(partial, folder / "x.h5")


MAZE_CHANGING = (MAZE.replace("runs = 3", "runs = 1").replace("checkpoint_every = 120", "checkpoint_every = 0")
                 + '[[changes]]\nat_trial = 500\nkind = "move_food"\nto = [3, 0]\n')  # fmt: skip


@pytest.fixture(scope="module")
def maze_changing(tmp_path_factory):
    """Run 0 of the maze with a change, recorded in this process without a stop."""
    folder = tmp_path_factory.mktemp("maze-changing")
    scenario = write_maze(folder)
    scenario.write_text(MAZE_CHANGING, encoding="utf-8")
    (folder / "a").mkdir()
    return in_process_history(folder / "a", scenario)


@pytest.mark.parametrize("stops", [(1,), (40, 1), (299, 1, 1), (500,), (1100,)])  # trials run before each stop
def test_resume_at_chosen_trials_is_bit_identical_maze(maze_changing, tmp_path, stops):
    """Stops across a snapshot (300), a change (at 500) and the exploit phase (from 1100)."""
    scenario = write_maze(tmp_path)
    scenario.write_text(MAZE_CHANGING, encoding="utf-8")
    (tmp_path / "b").mkdir()
    assert_identical(maze_changing, in_process_history(tmp_path / "b", scenario, stops))


def test_resume_at_chosen_trials_is_bit_identical_arena(tmp_path):
    scenario = write_arena(tmp_path)
    scenario.write_text(
        ARENA.replace("runs = 2", "runs = 1") + '[[changes]]\nat_trial = 20\nkind = "swap_inputs"\ninputs = [0, 2]\n'
    )
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    assert_identical(
        in_process_history(tmp_path / "a", scenario), in_process_history(tmp_path / "b", scenario, (7, 13, 1))
    )
