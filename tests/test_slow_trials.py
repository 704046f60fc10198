"""The action log (``record.actions_every``) and ``ncs-des trials``: where a slow trial's time went."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import h5py
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ncs_des import analysis as an
from ncs_des.analysis.slow import circling_seconds, revisit_seconds, seconds_by_cause, slow_trials

from helpers import assert_usage_error, cli

REPO = Path(__file__).resolve().parents[1]
PHOTOTAXIS = REPO / "scenarios" / "phototaxis.toml"
WOODS1 = REPO / "scenarios" / "woods1.toml"


# ------------------------------------------------------------ hand-computed
def test_circling_counts_turning_one_way_after_a_full_turn():
    """20 stretches of 0.1 s turning +0.5 rad: stretch k starts with 0.5 k behind it,
    so k = 13 .. 19 (6.5 rad and more >= 2 pi) count, 0.7 s; then 5 straight, then
    15 the other way (k = 13, 14 count: 0.2 s); a straight stretch starts a new run."""
    dh = [0.5] * 20 + [0.0] * 5 + [-0.5] * 15
    heading = np.r_[0.0, np.cumsum(dh)]
    t = np.arange(len(heading)) * 0.1
    path = np.column_stack([t, np.zeros_like(t), np.zeros_like(t), heading])
    assert circling_seconds(path) == pytest.approx(0.9)
    again = np.r_[0.0, np.cumsum([0.5] * 12 + [0.0] + [0.5] * 12)]  # never 2 pi in one run
    assert circling_seconds(np.column_stack([np.arange(26) * 0.1, np.zeros(26), np.zeros(26), again])) == 0.0


def test_circling_sees_a_heading_that_wraps():
    """Headings stored in [-pi, pi) turn by +0.4 rad a stretch: 0.4 k >= 2 pi from k = 16."""
    turned = np.arange(31) * 0.4
    wrapped = (turned + math.pi) % (2 * math.pi) - math.pi
    path = np.column_stack([np.arange(31) * 1.0, np.zeros(31), np.zeros(31), wrapped])
    assert circling_seconds(path) == pytest.approx(14.0)  # stretches 16 .. 29


def test_revisits_are_the_stretches_ending_near_an_old_place():
    """Out along x at 0.1 m/s for 10 s, and back: the pose at T > 10 s is where the
    robot was at 20 - T, 2T - 20 s before; with radius 0.05 and lag 5 the stretches
    ending at T = 13 .. 20 count (2T - 20 >= 5), 8 s."""
    t = np.arange(21.0)
    x = np.where(t <= 10, 0.1 * t, 0.1 * (20 - t))
    path = np.column_stack([t, x, np.full_like(t, 0.5), np.zeros_like(t)])
    assert revisit_seconds(path, radius=0.05, lag=5.0) == pytest.approx(8.0)
    assert revisit_seconds(path, radius=0.05, lag=5.0, block=3) == pytest.approx(8.0)  # blocks change nothing
    assert revisit_seconds(path, radius=0.05, lag=30.0) == 0.0
    assert revisit_seconds(path[:1], 0.05, 5.0) == circling_seconds(path[:1]) == 0.0  # one pose: no stretch
    assert revisit_seconds(path[:0], 0.05, 5.0) == circling_seconds(path[:0]) == 0.0


def test_seconds_by_cause_sum_the_durations_of_the_actions_each_cause_ended():
    log = {"duration": np.array([1.0, 0.5, 2.0, 0.25, 5.0, 3.0]),
           "cause": np.array(["bump", "dropped", "bump", "dropped", "timeout", "goal"])}  # fmt: skip
    assert seconds_by_cause(log) == {"bump_s": 3.0, "timeout_s": 5.0, "drop_s": 0.75}


# ------------------------------------------------------------ the action log, recorded
@pytest.fixture(scope="module")
def logged(tmp_path_factory):
    """Six phototaxis trials, every one's actions logged; and a maze with every other trial's."""
    folder = tmp_path_factory.mktemp("logged")
    sets = ["--set", "run.runs=1", "--set", "record.trajectory_every=0", "--no-progress"]
    assert (
        cli(
            folder, "run", PHOTOTAXIS, "-o", "p.h5", "--set", "run.trials=6", "--set", "record.actions_every=1", *sets
        ).returncode
        == 0
    )
    assert cli(folder, "run", WOODS1, "-o", "w.h5", "--set", "run.trials=25", "--set", "run.exploit_trials=0",
               "--set", "record.actions_every=2", *sets).returncode == 0  # fmt: skip
    return folder


def test_an_arena_action_log_adds_up_to_its_trial(logged):
    h = logged / "p.h5"
    assert an.logged_trials(h, 0, "action_logs") == list(range(6))
    assert an.trajectory_trials(h, 0) == list(range(6))  # a logged trial's path, though trajectory_every = 0
    for trial in range(6):
        log = an.action_log(h, 0, trial)
        row = {
            name: an.trials(h, name)[0, trial]
            for name in ("actions", "time_to_goal", "bumps", "timeouts", "drops", "reward", "reached")
        }
        assert len(log["start"]) == row["actions"]
        np.testing.assert_allclose(log["start"], np.r_[0.0, np.cumsum(log["duration"])[:-1]], atol=1e-9)  # back to back
        assert log["duration"].sum() == pytest.approx(row["time_to_goal"])
        for cause, name in (("bump", "bumps"), ("timeout", "timeouts"), ("dropped", "drops")):
            assert (log["cause"] == cause).sum() == row[name]
        assert (log["cause"][-1] == "goal") == bool(row["reached"]) and (log["cause"][:-1] != "goal").all()
        assert log["reward"].sum() == pytest.approx(row["reward"])
        assert set(log["action"]) <= {0, 1, 2} and (log["action_set_size"] >= 1).all()
        assert (log["action_set_size"] <= log["match_size"]).all()
        ends = an.trajectory(h, 0, trial)[:, 0]  # a pose at every event: each action's end is one
        assert np.isin(np.round(log["start"] + log["duration"], 6), np.round(ends, 6)).all()


def test_a_maze_action_log_is_every_other_trial_and_the_last(logged):
    h = logged / "w.h5"
    assert an.logged_trials(h, 0, "action_logs") == [*range(0, 25, 2), 24][:-1]  # 0, 2, .., 24 (the last is even)
    for trial in (0, 24):
        log = an.action_log(h, 0, trial)
        steps = an.trials(h, "steps")[0, trial]
        assert len(log["start"]) == steps and (log["duration"] == 1.0).all()  # a move is one tick, one "second"
        np.testing.assert_array_equal(log["start"], np.arange(steps))
        assert log["reward"].sum() == an.trials(h, "reward")[0, trial]
    with pytest.raises(Exception, match="run 0 has no action log for trial 1"):
        an.action_log(h, 0, 1)


# ------------------------------------------------------------ ncs-des trials
def test_the_slow_trials_are_those_beyond_the_factor_with_the_logs_figures(logged):
    h = logged / "p.h5"
    found = slow_trials(h, 0, factor=1.5)
    with h5py.File(h) as f:
        optimum = f["runs/0"].attrs["optimal_time"]  # the run's own: the world's at its end
    times = an.trials(h, "time_to_goal")[0]
    assert found["optimum"] == pytest.approx(optimum)
    assert [r[0] for r in found["rows"]] == [t for t in range(6) if times[t] > 1.5 * optimum]
    for row in found["rows"]:
        cells = dict(zip(found["columns"], row, strict=False))
        log = an.action_log(h, 0, cells["trial"])
        assert cells["bump_s"] == pytest.approx(log["duration"][log["cause"] == "bump"].sum())
        assert cells["x_optimum"] == pytest.approx(cells["time_s"] / optimum)
        assert 0 <= cells["revisit_s"] <= cells["time_s"] and 0 <= cells["circling_s"] <= cells["time_s"]
    assert len(slow_trials(h, 0, factor=0)["rows"]) == 6


def test_the_trials_command_prints_the_table_and_the_picture_command(logged):
    proc = cli(logged, "trials", "p.h5", "--slow", "0")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert lines[0].startswith("p.h5: run 0: 6 of 6 trials took more than 0 x the optimum (")
    assert lines[1].split() == slow_trials(logged / "p.h5", 0, 0)["columns"]
    assert [line.split()[0] for line in lines[2:8]] == [str(t) for t in range(6)]
    assert lines[-1] == "the path of a trial: ncs-des plot p.h5 --run 0 --trajectory 0"
    picture = cli(logged, *lines[-1].split(": ")[1].split()[1:])
    assert picture.returncode == 0 and (logged / "p-arena-run0-trial0.png").is_file(), picture.stderr
    rows = list(csv.reader(cli(logged, "trials", "p.h5", "--slow", "0", "--csv").stdout.splitlines()))
    assert rows[0] == lines[1].split() and [r[0] for r in rows[1:]] == [str(t) for t in range(6)]
    assert float(rows[1][1]) == pytest.approx(an.trials(logged / "p.h5", "time_to_goal")[0, 0])


def test_without_the_log_the_counts_are_shown_and_the_option_named(logged, tmp_path):
    assert (
        cli(
            tmp_path, "run", PHOTOTAXIS, "-o", "q.h5", "--set", "run.trials=3", "--set", "run.runs=1", "--no-progress"
        ).returncode
        == 0
    )
    proc = cli(tmp_path, "trials", "q.h5", "--slow", "0")  # the scenario logs the paths of trials 0 and 2 (the last)
    lines = proc.stdout.strip().splitlines()
    assert proc.returncode == 0 and len(lines) == 7, proc.stdout
    first, second = lines[2].split(), lines[3].split()
    assert first[4] == str(int(an.trials(tmp_path / "q.h5", "bumps")[0, 0]))  # the counts are there
    assert [first[k] for k in (5, 7, 9)] == ["-"] * 3 and "-" not in (first[10], first[11])  # the path is, the log not
    assert [second[k] for k in (5, 7, 9, 10, 11)] == ["-"] * 5
    assert lines[-2] == "'-': not logged; record.actions_every = 1 logs every trial's actions and path"
    assert lines[-1] == "the path of a trial: ncs-des plot q.h5 --run 0 --trajectory 0"


def test_a_maze_lists_steps_against_its_optimum(logged):
    proc = cli(logged, "trials", "w.h5", "--slow", "3")
    with h5py.File(logged / "w.h5") as f:
        optimum = f["runs/0"].attrs["optimal_steps"]
    steps = an.trials(logged / "w.h5", "steps")[0]
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert (
        lines[0]
        == f"w.h5: run 0: {int((steps > 3 * optimum).sum())} of 25 trials took more than 3 x the optimum "
        f"({optimum:.3g} steps)"
    )
    assert lines[1].split() == ["trial", "steps", "x_optimum"]


@pytest.mark.parametrize("args, expected", [
    (["--slow", "-1"], "--slow: expected a number >= 0, got -1.0"),
    (["--slow", "nan"], "--slow: expected a number >= 0, got nan"),
    (["--optimum", "0"], "--optimum: expected a number > 0, got 0.0"),
    (["--run", "3"], "p.h5: no run 3 (runs: [0])"),
])  # fmt: skip
def test_a_bad_trials_request_is_one_line(logged, args, expected):
    assert assert_usage_error(cli(logged, "trials", "p.h5", *args)) == f"ncs-des: error: {expected}"


@given(st.lists(st.tuples(st.floats(0.01, 1.0), st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(-1.0, 1.0)),
                min_size=1, max_size=60),
       st.floats(0.01, 0.5), st.floats(0.0, 10.0), st.integers(1, 70))  # fmt: skip
@settings(max_examples=150, deadline=None)
def test_the_figures_of_any_path_are_within_its_time(moves, radius, lag, block):
    """Any path (stretches of random length, step and turn): both figures between 0
    and the path's time; revisits grow with the radius; the block size changes nothing."""
    steps = np.array(moves)
    path = np.vstack([np.zeros(4), np.cumsum(steps, axis=0)])
    total = path[-1, 0]
    assert 0.0 <= circling_seconds(path) <= total + 1e-9
    seen = revisit_seconds(path, radius, lag)
    assert 0.0 <= seen <= total + 1e-9
    assert revisit_seconds(path, 2 * radius, lag) >= seen
    assert revisit_seconds(path, radius, lag, block=block) == seen


@pytest.mark.parametrize("damage, expected", [
    (lambda ds: np.zeros((3, 5)), "has shape (3, 5), expected (n, 8) rows of start, duration, action"),
    (lambda ds: np.where(np.arange(8) == 4, 99.0, ds[()]), "has a cause code outside 0..6"),
])  # fmt: skip
def test_a_damaged_action_log_is_one_line(logged, tmp_path, damage, expected):
    copy = tmp_path / "p.h5"
    copy.write_bytes((logged / "p.h5").read_bytes())
    with h5py.File(copy, "r+") as f:
        ds = f["runs/0/action_logs/0"]
        value = damage(ds)
        del f["runs/0/action_logs/0"]
        f["runs/0/action_logs/0"] = value
    line = assert_usage_error(cli(tmp_path, "trials", "p.h5", "--slow", "0"))  # every trial: the damaged one is read
    assert expected in line and line.startswith("ncs-des: error: p.h5: "), line


def test_the_bumps_are_drawn_where_the_robot_stood_after_each():
    """Poses at 0, 1, 2.5, 4 s; actions ending at 1 (bump), 2.5 (dropped), 4 (bump): the bumps at poses 1 and 3."""
    from ncs_des.plotting.arena import bump_points

    rows = np.array([[0.0, 0.0, 0.0, 0.0], [1.0, 0.1, 0.2, 0.0], [2.5, 0.3, 0.4, 0.0], [4.0, 0.5, 0.6, 0.0]])
    log = {
        "start": np.array([0.0, 1.0, 2.5]),
        "duration": np.array([1.0, 1.5, 1.5]),
        "cause": np.array(["bump", "dropped", "bump"]),
    }
    np.testing.assert_array_equal(bump_points(rows, log), [[0.1, 0.2], [0.5, 0.6]])


def test_a_logged_trials_picture_marks_its_bumps(logged, tmp_path):
    trial = int(np.argmax(an.trials(logged / "p.h5", "bumps")[0]))
    proc = cli(logged, "plot", "p.h5", "--run", "0", "--trajectory", trial, "-o", tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / f"p-arena-run0-trial{trial}.png").stat().st_size > 10_000


def test_logging_actions_changes_no_result(logged, tmp_path):
    """The same six trials without the log: every per-trial dataset bit for bit the same."""
    sets = ["--set", "run.runs=1", "--set", "record.trajectory_every=0", "--set", "run.trials=6", "--no-progress"]
    assert cli(tmp_path, "run", PHOTOTAXIS, "-o", "n.h5", *sets).returncode == 0
    with h5py.File(logged / "p.h5") as a, h5py.File(tmp_path / "n.h5") as b:
        assert sorted(a["runs/0/trials"]) == sorted(b["runs/0/trials"]) and "action_logs" not in b["runs/0"]
        for name in a["runs/0/trials"]:
            np.testing.assert_array_equal(a["runs/0/trials"][name][()], b["runs/0/trials"][name][()], err_msg=name)
