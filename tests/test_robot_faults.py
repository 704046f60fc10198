"""Faults over the robot link, end to end: ``ncs-des run`` of scenarios/phototaxis-robot.toml
against ``ncs-des robot serve`` (the simulated LinuxBot) or a fake robot, on loopback.

Each fault ends in one line and a non-zero status, never a traceback or a hang;
a lost robot (disconnected, or silent: the server stopped with SIGSTOP) leaves
the run checkpointed at its last trial boundary, and the resume command it
prints completes the run once the robot is back.  Every wait is bounded: a
process's exit or output line with a timeout.
"""

from __future__ import annotations

import os
import select
import shlex
import signal
import socket
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from robot_fake import FakeRobot

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "phototaxis-robot.toml"
#: short trials: the robot's clock at 50x wall time, trials cut at 20 s of it (0.4 s of wall time)
SHORT = ["--set", "world.max_trial_seconds=20", "--set", "run.runs=1"]


class Served:
    """``ncs-des robot serve`` of the robot scenario at ``port`` (0: a free one, read from its first line)."""

    def __init__(self, *flags: str, port: int = 0):
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "ncs_des", "robot", "serve", str(SCENARIO), "--address",
             f"tcp://127.0.0.1:{port}", *flags], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            env={**os.environ, "PYTHONUNBUFFERED": "1"})  # fmt: skip
        assert self.proc.stdout is not None
        ready, _, _ = select.select([self.proc.stdout], [], [], 20.0)
        assert ready, "no line from the server within 20 s"
        first = self.proc.stdout.readline().strip()
        assert first.startswith("listening on tcp://127.0.0.1:"), first
        self.address = first.removeprefix("listening on ")
        self.port = int(self.address.rsplit(":", 1)[1])

    def stop(self) -> None:
        if self.proc.poll() is None:
            os.kill(self.proc.pid, signal.SIGCONT)
            self.proc.send_signal(signal.SIGTERM)
        self.proc.communicate(timeout=20)


@pytest.fixture
def serve():
    started: list[Served] = []

    def start(*flags, port: int = 0) -> Served:
        started.append(Served(*flags, port=port))
        return started[-1]

    yield start
    for s in started:
        s.stop()


def run(tmp_path, address: str, *extra: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ncs_des", "run", str(SCENARIO), "-o", "out.h5", "--no-progress",
                           "--set", f"world.address={address}", *SHORT, *extra], capture_output=True, text=True,
                          cwd=tmp_path, timeout=timeout)  # fmt: skip


def one_line(proc: subprocess.CompletedProcess) -> str:
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and "Traceback" not in proc.stderr, (proc.returncode, proc.stderr)
    return lines[0]


def trials(path: Path) -> dict:
    with h5py.File(path, "r") as f:
        group = f["runs/0/trials"]
        return {k: group[k][:] for k in ("trial", "reached", "overruns", "stale_samples", "time_to_goal")}


def resume(tmp_path, line: str) -> subprocess.CompletedProcess:
    """Run the command a stopped run printed after "resume with: "."""
    words = shlex.split(line.split("resume with: ", 1)[1])
    assert words[:2] == ["ncs-des", "run"] and words[-1] == "--resume", words
    return subprocess.run([sys.executable, "-m", "ncs_des", *words[1:], "--no-progress"], capture_output=True,
                          text=True, cwd=tmp_path, timeout=90)  # fmt: skip


@pytest.mark.parametrize("physics", ["stepped", "events"])  # the server's arena (events: the default)
def test_a_short_run_over_the_link_records_overruns(tmp_path, serve, physics):
    server = serve("--speed", "50", *(["--set", "world.physics=stepped"] if physics == "stepped" else []))
    proc = run(tmp_path, server.address, "--set", "run.trials=3", "--set", "world.max_trial_seconds=300")
    assert proc.returncode == 0, proc.stderr
    got = trials(tmp_path / "out.h5")
    assert got["trial"].tolist() == [0, 1, 2] and got["overruns"].dtype == np.int64
    assert (got["overruns"] >= 0).all() and (got["stale_samples"] >= 0).all()
    with h5py.File(tmp_path / "out.h5", "r") as f:
        assert f.attrs["world_kind"] == "robot"
        assert f.attrs["optimal_time"] == pytest.approx(11.967214)  # the event arena's (the learner's side)


def test_a_refused_connection_is_one_line_with_the_resume_command(tmp_path):
    with socket.socket() as s:  # a port nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    line = one_line(run(tmp_path, f"tcp://127.0.0.1:{port}", "--set", "run.trials=2", timeout=30))
    assert line.startswith(f"ncs-des: error: tcp://127.0.0.1:{port}: could not connect to the robot"), line
    assert "resume with: ncs-des run" in line and line.endswith("--resume")


def test_a_robot_that_never_answers_the_hello_is_one_line(tmp_path):
    with FakeRobot(silent_hello=True) as robot:
        proc = run(tmp_path, robot.address, "--set", "run.trials=2", "--set", "world.connect_timeout_s=0.5",
                   timeout=30)
    line = one_line(proc)
    assert "the robot accepted the connection but sent no hello within connect_timeout_s = 0.5 s" in line


def test_an_out_of_spec_message_is_one_line_naming_the_address_and_the_message(tmp_path):
    with FakeRobot(script=[(5000, "goal", 100)], speed=10, bad=(3, b'{"type":"sensors","t":1}\n')) as robot:
        line = one_line(run(tmp_path, robot.address, "--set", "run.trials=2", timeout=30))
    assert line.startswith(f"ncs-des: error: {robot.address}: message 4 (sensors): field 'values'"), line


def test_latency_and_jitter_work_and_overruns_are_counted(tmp_path, serve):
    server = serve("--speed", "20", "--latency", "20", "--jitter", "20")
    proc = run(tmp_path, server.address, "--set", "run.trials=2")
    assert proc.returncode == 0, proc.stderr
    got = trials(tmp_path / "out.h5")
    assert got["trial"].tolist() == [0, 1] and got["overruns"].dtype == np.int64


def test_lost_sensor_messages_are_counted_as_stale_samples(tmp_path, serve):
    server = serve("--speed", "20", "--drop", "0.5", "--seed", "3")
    proc = run(tmp_path, server.address, "--set", "run.trials=2")
    assert proc.returncode == 0, proc.stderr
    assert trials(tmp_path / "out.h5")["stale_samples"].sum() > 0


def test_a_robot_disconnecting_mid_run_checkpoints_and_resume_completes_it(tmp_path, serve):
    server = serve("--speed", "50", "--disconnect-after", "1.5")
    line = one_line(run(tmp_path, server.address, "--set", "run.trials=12"))
    assert f"{server.address}: the robot closed the connection" in line and "the run keeps its checkpoint" in line
    checkpoint = tmp_path / "out.h5.partial" / "runs" / "0" / "checkpoint.npz"
    assert checkpoint.is_file() and not (tmp_path / "out.h5").exists()
    server.stop()
    back = serve("--speed", "50", port=server.port)  # the robot is back, at the same address
    assert back.address == server.address
    proc = resume(tmp_path, line)
    assert proc.returncode == 0, proc.stderr
    assert trials(tmp_path / "out.h5")["trial"].tolist() == list(range(12))


def test_a_robot_falling_silent_checkpoints_and_resume_completes_it(tmp_path, serve):
    server = serve("--speed", "50")
    proc = subprocess.Popen([sys.executable, "-m", "ncs_des", "run", str(SCENARIO), "-o", "out.h5", "--no-progress",
                             "--set", f"world.address={server.address}", *SHORT, "--set", "run.trials=6",
                             "--set", "world.silence_timeout_s=1"], stderr=subprocess.PIPE, text=True,
                            cwd=tmp_path)  # fmt: skip
    checkpoint = tmp_path / "out.h5.partial" / "runs" / "0" / "checkpoint.npz"
    for _ in range(600):  # wait (at most 30 s) for the first trial boundary's checkpoint
        try:
            proc.wait(timeout=0.05)
            break
        except subprocess.TimeoutExpired:
            if checkpoint.is_file():
                break
    assert proc.poll() is None and checkpoint.is_file()
    os.kill(server.proc.pid, signal.SIGSTOP)  # the robot falls silent
    _, err = proc.communicate(timeout=20)
    lines = err.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, err
    assert "the robot fell silent (no message for silence_timeout_s = 1 s)" in lines[0], lines[0]
    os.kill(server.proc.pid, signal.SIGCONT)  # back
    done = resume(tmp_path, lines[0])
    assert done.returncode == 0, done.stderr
    assert trials(tmp_path / "out.h5")["trial"].tolist() == list(range(6))
