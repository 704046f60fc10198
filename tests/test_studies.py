"""Studies: ``ncs-des sweep`` over a grid, each point the history ``ncs-des run`` writes; resumable; bad files
refused."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from helpers import assert_identical, assert_usage_error, cli, listing

REPO = Path(__file__).resolve().parents[1]
WOODS1 = REPO / "scenarios" / "woods1.toml"

STUDY = f"""\
title = "tiny"
scenario = "{WOODS1}"
replicates = 2
[set]
"run.trials" = 80
"run.exploit_trials" = 10
"learner.population" = 100
[grid]
"learner.tau" = [0.05, 0.1]
"params.mlp.weight_bounds" = [[-1.0, 1.0], [-inf, inf]]
"""
POINTS = [("0.05", "[-1.0, 1.0]"), ("0.05", "[-inf, inf]"), ("0.1", "[-1.0, 1.0]"), ("0.1", "[-inf, inf]")]


def write_study(folder: Path, text: str = STUDY) -> str:
    (folder / "study.toml").write_text(text, encoding="utf-8")
    return "study.toml"


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    """The tiny study, swept with --jobs 2."""
    folder = tmp_path_factory.mktemp("sweep")
    proc = cli(folder, "sweep", write_study(folder), "-o", "out", "--jobs", "2", "--no-progress")
    assert proc.returncode == 0, proc.stderr
    return folder / "out"


@pytest.mark.slow
def test_the_index_has_a_row_per_point_in_grid_order(swept):
    rows = list(csv.reader((swept / "index.csv").read_text().splitlines()))
    assert rows[0] == ["point", "learner.tau", "params.mlp.weight_bounds", "file", "replicates_done"]
    assert rows[1:] == [[str(i), tau, bounds, f"point-{i:03d}.h5", "2"] for i, (tau, bounds) in enumerate(POINTS)]
    assert listing(swept) == ["index.csv", "point-000.h5", "point-001.h5", "point-002.h5", "point-003.h5", "study.json"]


@pytest.mark.slow
@pytest.mark.parametrize("number", [0, 3])
def test_each_point_is_the_history_ncs_des_run_writes(swept, tmp_path, number):
    tau, bounds = POINTS[number]
    sets = ["run.trials=80", "run.exploit_trials=10", "learner.population=100", f"learner.tau={tau}",
            f"params.mlp.weight_bounds={bounds}", "run.runs=2"]  # fmt: skip
    proc = cli(tmp_path, "run", WOODS1, "-o", "alone.h5", "--no-progress", *(x for s in sets for x in ("--set", s)))
    assert proc.returncode == 0, proc.stderr
    assert_identical(swept / f"point-{number:03d}.h5", tmp_path / "alone.h5")


@pytest.mark.slow
def test_points_differ_only_in_their_settings(swept):
    """Common random numbers: the same seed everywhere, so tau changes the steps, the seed does not."""
    import h5py

    with h5py.File(swept / "point-000.h5") as a, h5py.File(swept / "point-002.h5") as b:
        assert a["runs/0"].attrs["seed_entropy"] == b["runs/0"].attrs["seed_entropy"]
        assert a["runs/0/trials/steps"][()].tolist() != b["runs/0/trials/steps"][()].tolist()


@pytest.mark.slow
def test_the_process_pool_and_one_process_give_the_same_files(swept, tmp_path):
    proc = cli(tmp_path, "sweep", write_study(tmp_path), "-o", "one", "--no-progress")
    assert proc.returncode == 0, proc.stderr
    for i in range(len(POINTS)):
        assert_identical(tmp_path / "one" / f"point-{i:03d}.h5", swept / f"point-{i:03d}.h5")


@pytest.mark.slow
def test_rerunning_a_finished_sweep_runs_nothing(swept, tmp_path):
    before = {p.name: p.stat().st_mtime_ns for p in swept.glob("point-*.h5")}
    proc = cli(swept.parent, "sweep", "study.toml", "-o", "out", "--no-progress")
    assert proc.returncode == 0, proc.stderr
    assert {p.name: p.stat().st_mtime_ns for p in swept.glob("point-*.h5")} == before


@pytest.mark.slow
def test_the_same_study_named_by_another_path_resumes_and_another_scenario_is_refused(tmp_path):
    """Compared by scenario text, replicates and settings, not by the paths they were named by."""
    (tmp_path / "a").mkdir()
    relative = os.path.relpath(WOODS1, tmp_path / "a")
    text = (
        STUDY.replace(f'"{WOODS1}"', f'"{relative}"')
        .replace('"run.trials" = 80', '"run.trials" = 20')
        .replace("replicates = 2", "replicates = 1")
    )
    text = text.replace('"params.mlp.weight_bounds" = [[-1.0, 1.0], [-inf, inf]]\n', "").replace(
        "[0.05, 0.1]", "[0.05]"
    )
    write_study(tmp_path / "a", text)
    assert cli(tmp_path / "a", "sweep", "study.toml", "-o", "out", "--no-progress").returncode == 0
    before = (tmp_path / "a" / "out" / "point-000.h5").stat().st_mtime_ns
    proc = cli(tmp_path, "sweep", tmp_path / "a" / "study.toml", "-o", tmp_path / "a" / "out", "--no-progress")
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "a" / "out" / "point-000.h5").stat().st_mtime_ns == before
    (tmp_path / "woods1.toml").write_text(WOODS1.read_text() + "# edited\n")
    write_study(tmp_path, text.replace(f'"{relative}"', f'"{tmp_path / "woods1.toml"}"'))
    line = assert_usage_error(cli(tmp_path, "sweep", "study.toml", "-o", "a/out", "--no-progress"))
    assert "holds a study with another scenario; use another -o" in line, line


#: two points of long replicates, checkpointed: a sweep that a kill or a signal finds under way
LONG = (
    STUDY.replace('"run.trials" = 80', '"run.trials" = 600')
    .replace("[set]", '[set]\n"record.checkpoint_every" = 100')
    .replace('"params.mlp.weight_bounds" = [[-1.0, 1.0], [-inf, inf]]\n', "")
)


@pytest.fixture(scope="module")
def long_swept(tmp_path_factory):
    """The reference for the interrupted sweeps: LONG swept, uninterrupted, on the process pool."""
    folder = tmp_path_factory.mktemp("long")
    proc = cli(folder, "sweep", write_study(folder, LONG), "-o", "out", "--jobs", "2", "--no-progress")
    assert proc.returncode == 0, proc.stderr
    return folder / "out"


@pytest.mark.slow
def test_a_killed_sweep_rerun_finishes_with_identical_files(long_swept, tmp_path):
    """SIGKILL of the whole sweep (its workers too) mid-way; the same command again resumes it."""
    write_study(tmp_path, LONG)
    proc = subprocess.Popen([sys.executable, "-m", "ncs_des", "sweep", "study.toml", "-o", "out",
                             "--jobs", "2", "--no-progress"],
                            cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)  # fmt: skip
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if list((tmp_path / "out").glob("point-*.h5.partial/runs/*/checkpoint.npz")):
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the sweep ended before it could be killed"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    again = cli(tmp_path, "sweep", "study.toml", "-o", "out", "--jobs", "2", "--no-progress")
    assert again.returncode == 0, again.stderr
    for i in range(2):
        assert_identical(tmp_path / "out" / f"point-{i:03d}.h5", long_swept / f"point-{i:03d}.h5")


@pytest.mark.slow
def test_a_changed_study_is_refused_not_mixed_in(swept):
    changed = swept.parent / "changed"
    changed.mkdir()
    write_study(changed, STUDY.replace("[0.05, 0.1]", "[0.05, 0.2]"))
    line = assert_usage_error(cli(changed, "sweep", "study.toml", "-o", swept, "--no-progress"))
    assert "point-002.h5 was run with" in line and "learner.tau=0.2" in line and "use another -o" in line, line


@pytest.mark.parametrize(
    "edit, expected",
    [
        pytest.param(lambda t: "colour = 3\n" + t, "study.toml: colour: unknown key", id="unknown-key"),
        pytest.param(lambda t: t[: t.index("[grid]")] + "[grid]\n",
                     "study.toml: the grid is empty and no points are listed", id="empty-grid"),
        pytest.param(lambda t: t.replace("[0.05, 0.1]", "[]"), "'learner.tau' has no values", id="no-values"),
        pytest.param(lambda t: t + '"learner.betta" = [1]\n',
                     "point 0 (learner.tau = 0.05, params.mlp.weight_bounds = [-1.0, 1.0], "
                     "learner.betta = 1): ", id="not-a-scenario-key"),
        pytest.param(lambda t: t.replace("[0.05, 0.1]", "[0.05, 1.5]"),
                     "point 2 (learner.tau = 1.5, params.mlp.weight_bounds = "
                     "[-1.0, 1.0]): ", id="invalid-value-at-one-point"),
        pytest.param(lambda t: t.replace("replicates = 2", "replicates = 0"),
                     "replicates: Input should be greater than or equal to 1",
                     id="no-replicates"),
        pytest.param(lambda t: t + '"run.runs" = [3]\n', "run.runs is the study's replicates", id="runs-in-grid"),
        pytest.param(lambda t: t.replace(str(WOODS1), "nowhere.toml"), "nowhere.toml: cannot read scenario",
                     id="no-scenario"),
    ],
)  # fmt: skip
def test_a_bad_study_file_is_one_line(tmp_path, edit, expected):
    name = write_study(tmp_path, edit(STUDY))
    line = assert_usage_error(cli(tmp_path, "sweep", name, "-o", "out", "--no-progress"))
    assert expected in line, line
    assert listing(tmp_path) == ["study.toml"]


def test_a_folder_of_other_files_is_refused(tmp_path):
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "notes.txt").write_text("mine")
    line = assert_usage_error(cli(tmp_path, "sweep", write_study(tmp_path), "-o", "out", "--no-progress"))
    assert "holds files but no study.json" in line, line


@pytest.mark.slow
def test_the_study_summary_is_mean_and_t_interval_over_replicates(swept):
    """Point 1's exploit steps, by hand from its per-trial rows: the mean over
    replicates of each replicate's mean exploit steps, +- t(0.975, 1) s / sqrt(2)."""
    import numpy as np

    from ncs_des import analysis

    proc = cli(swept.parent, "summary", "out", "--csv")
    assert proc.returncode == 0, proc.stderr
    rows = list(csv.DictReader(proc.stdout.splitlines()))
    assert [r["point"] for r in rows] == ["0", "1", "2", "3"] and rows[1]["replicates"] == "2"
    steps = analysis.trials(swept / "point-001.h5", "steps")
    exploit = analysis.trials(swept / "point-001.h5", "exploit") == 1
    each = np.array([steps[i][exploit[i]].mean() for i in range(2)])
    assert float(rows[1]["exploit_steps"]) == pytest.approx(each.mean(), rel=1e-12)
    assert float(rows[1]["exploit_steps_pm"]) == pytest.approx(12.706 * each.std(ddof=1) / np.sqrt(2), rel=1e-12)
    text = cli(swept.parent, "summary", "out")
    assert text.returncode == 0 and text.stdout.splitlines()[0].split()[:4] == [
        "point",
        "learner.tau",
        "params.mlp.weight_bounds",
        "replicates",
    ]


@pytest.mark.slow
def test_plot_by_a_grid_key_draws_one_line_per_value(swept, tmp_path):
    proc = cli(swept.parent, "plot", "out", "--by", "learner.tau", "-o", tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in tmp_path.glob("*.png")) == [
        f"by-learner.tau-{g}-{n}.png" for g in (0, 1) for n in ("mean_match_size", "steps")
    ]
    assert (tmp_path / "by-learner.tau-0-steps.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    line = assert_usage_error(cli(swept.parent, "plot", "out", "--by", "learner.beta"))
    assert "not a grid key of the study (grid keys: learner.tau, params.mlp.weight_bounds)" in line


# ------------------------------------------------------------------ listed points
LISTED = f"""\
title = "probes"
scenario = "{WOODS1}"
replicates = 1
[set]
"run.trials" = 60
"run.exploit_trials" = 10
"learner.population" = 100
[[points]]
name = "base"
[[points]]
name = "beta05"
set = {{ "learner.beta" = 0.5, "learner.population" = 120 }}
[[points]]
name = "rbf"
scenario = "{REPO / "scenarios" / "woods1-rbf.toml"}"
[grid]
"learner.tau" = [0.05, 0.1]
"""


@pytest.fixture(scope="module")
def listed(tmp_path_factory):
    folder = tmp_path_factory.mktemp("listed")
    proc = cli(folder, "sweep", write_study(folder, LISTED), "-o", "out", "--jobs", "2", "--no-progress")
    assert proc.returncode == 0, proc.stderr
    return folder / "out"


@pytest.mark.slow
def test_listed_points_times_the_grid_in_list_order(listed):
    rows = list(csv.reader((listed / "index.csv").read_text().splitlines()))
    assert rows[0] == ["point", "name", "learner.tau", "file", "replicates_done"]
    names = [(n, t) for n in ("base", "beta05", "rbf") for t in ("0.05", "0.1")]
    assert rows[1:] == [[str(i), n, t, f"point-{i:03d}.h5", "1"] for i, (n, t) in enumerate(names)]
    summary = cli(listed.parent, "summary", "out")
    assert summary.returncode == 0 and summary.stdout.splitlines()[4].split()[:4] == ["3", "beta05", "0.1", "1"]


@pytest.mark.slow
@pytest.mark.parametrize(
    "number, scenario, sets",
    [
        # the point's set after the study's
        (3, WOODS1, ["learner.beta=0.5", "learner.population=120", "learner.tau=0.1"]),
        (4, REPO / "scenarios" / "woods1-rbf.toml", ["learner.tau=0.05"]),  # its own scenario
    ],
)
def test_a_listed_point_is_the_history_ncs_des_run_writes(listed, tmp_path, number, scenario, sets):
    sets = ["run.trials=60", "run.exploit_trials=10", "learner.population=100", *sets, "run.runs=1"]
    proc = cli(tmp_path, "run", scenario, "-o", "alone.h5", "--no-progress", *(x for s in sets for x in ("--set", s)))
    assert proc.returncode == 0, proc.stderr
    assert_identical(listed / f"point-{number:03d}.h5", tmp_path / "alone.h5")


@pytest.mark.parametrize(
    "edit, expected",
    [
        pytest.param(lambda t: t.replace('name = "rbf"', 'name = "base"'), "points: two points are named 'base'",
                     id="same-name"),
        pytest.param(lambda t: t.replace('"learner.beta" = 0.5', '"run.runs" = 3'),
                     "run.runs is the study's replicates", id="runs-in-a-point"),
        pytest.param(lambda t: t.replace('"learner.beta" = 0.5', '"learner.betta" = 0.5'),
                     "point 2 (name = beta05, learner.tau = 0.05): ", id="not-a-scenario-key-in-a-point"),
        pytest.param(lambda t: t.replace('name = "base"', 'name = "base"\ncolour = 1'), "points.0.colour: unknown key",
                     id="unknown-point-key"),
        pytest.param(lambda t: t.replace("woods1-rbf.toml", "nowhere.toml"), "nowhere.toml: cannot read scenario",
                     id="no-point-scenario"),
    ],
)  # fmt: skip
def test_a_bad_listed_point_is_one_line(tmp_path, edit, expected):
    line = assert_usage_error(cli(tmp_path, "sweep", write_study(tmp_path, edit(LISTED)), "-o", "out", "--no-progress"))
    assert expected in line, line
    assert listing(tmp_path) == ["study.toml"]


# ------------------------------------------------------------------ Dask
@pytest.mark.slow
def test_a_local_dask_cluster_gives_the_files_of_the_process_pool(swept, tmp_path):
    proc = cli(tmp_path, "sweep", write_study(tmp_path), "-o", "dk", "--dask", "--jobs", "2", "--no-progress")
    assert proc.returncode == 0, proc.stderr
    for i in range(len(POINTS)):
        assert_identical(tmp_path / "dk" / f"point-{i:03d}.h5", swept / f"point-{i:03d}.h5")
    assert (tmp_path / "dk" / "index.csv").read_text() == (swept / "index.csv").read_text()


@pytest.mark.slow
def test_ctrl_c_stops_a_dask_sweep_keeping_what_finished_and_the_rerun_is_identical(long_swept, tmp_path):
    """SIGINT to the sweep's process group, as Ctrl-C sends it (the LocalCluster's
    processes get it too): status 130, one line, no traceback; the same command
    again finishes with the files of a sweep on the pool."""
    write_study(tmp_path, LONG)
    proc = subprocess.Popen([sys.executable, "-m", "ncs_des", "sweep", "study.toml", "-o", "out",
                             "--dask", "--jobs", "2", "--no-progress"],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)  # fmt: skip
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not (tmp_path / "out" / "index.csv").is_file():
        time.sleep(0.05)
    time.sleep(0.5)  # the tasks submitted, none finished
    os.killpg(proc.pid, signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "ncs-des: stopped by SIGINT:" in err and "to run again from their start" in err and "Traceback" not in err, (
        err
    )
    again = cli(tmp_path, "sweep", "study.toml", "-o", "out", "--dask", "--jobs", "2", "--no-progress")
    assert again.returncode == 0, again.stderr
    for i in range(2):
        assert_identical(tmp_path / "out" / f"point-{i:03d}.h5", long_swept / f"point-{i:03d}.h5")


@pytest.fixture
def cluster():
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c,
        distributed.Client(c) as client,
    ):
        yield c, client


@pytest.mark.slow
def test_a_worker_killed_during_a_task_is_retried_and_the_files_are_the_same(long_swept, cluster, tmp_path):
    """An existing scheduler (--dask ADDRESS); one worker SIGKILLed while it runs a
    replicate: Dask reruns the task, the sweep finishes, its files those of a sweep on the pool."""
    c, client = cluster
    write_study(tmp_path, LONG)
    proc = subprocess.Popen([sys.executable, "-m", "ncs_des", "sweep", "study.toml", "-o", "out",
                             "--dask", c.scheduler_address, "--no-progress"],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    deadline = time.monotonic() + 60
    busy = []
    while time.monotonic() < deadline and not busy:
        busy = [worker for worker, keys in client.processing().items() if keys]
        time.sleep(0.05)
    assert busy, "no task reached a worker"
    time.sleep(0.3)  # into the replicate
    pids = client.run(os.getpid)
    os.kill(pids[busy[0]], signal.SIGKILL)
    out, err = proc.communicate(timeout=180)
    assert proc.returncode == 0, err
    for i in range(2):
        assert_identical(tmp_path / "out" / f"point-{i:03d}.h5", long_swept / f"point-{i:03d}.h5")


@pytest.fixture
def quick_connect(monkeypatch):
    """The client gives up on an unreachable scheduler after 0.5 s, not the 5 s it allows a real one."""
    from ncs_des.studies import on_dask

    monkeypatch.setattr(on_dask, "CONNECT_SECONDS", 0.5)


def test_an_unreachable_scheduler_is_one_line_and_writes_nothing(tmp_path, quick_connect):
    line = assert_usage_error(
        cli(tmp_path, "sweep", write_study(tmp_path), "-o", "out", "--dask", "tcp://127.0.0.1:9", "--no-progress")
    )
    assert "--dask tcp://127.0.0.1:9: cannot reach the scheduler" in line
    assert listing(tmp_path) == ["study.toml"]


@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="--jobs 2 needs two CPUs")
def test_the_memory_check_counts_the_replicates_a_sweep_runs_at_once(tmp_path, monkeypatch, capsys):
    """A point that fits alone, but not twice at once, is refused with --jobs 2 before anything is written."""
    from ncs_des.cli.main import main
    from ncs_des.config.loading import load
    from ncs_des.runs import memory
    from ncs_des.worlds.registry import make_world

    cfg = load(WOODS1, ["learner.population=100", "learner.tau=0.05"]).config
    one = memory.check_memory(cfg, make_world(cfg.world, WOODS1.parent), parallel=1, free=10**12)
    monkeypatch.setattr(memory, "available", lambda: one + one // 2)
    monkeypatch.chdir(tmp_path)
    assert main(["sweep", write_study(tmp_path), "-o", "out", "--jobs", "2", "--no-progress"]) == 2
    line = capsys.readouterr().err.strip()
    assert line.startswith(
        "ncs-des: error: study.toml: point 0 (learner.tau = 0.05, params.mlp.weight_bounds = [-1.0, 1.0]): "
    )
    assert "2 replicates at once need about" in line, line
    assert listing(tmp_path) == ["study.toml"]


def test_jobs_beyond_this_machine_are_not_capped_but_unused_with_a_scheduler(tmp_path, quick_connect):
    """--dask ADDRESS: the scheduler's workers run the replicates; --jobs is noted as unused, not capped at local
    CPUs."""
    proc = cli(
        tmp_path,
        "sweep",
        write_study(tmp_path),
        "-o",
        "out",
        "--dask",
        "tcp://127.0.0.1:9",
        "--jobs",
        "64",
        "--no-progress",
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines()[0] == (
        "ncs-des: note: --jobs 64 is not used with --dask tcp://127.0.0.1:9: the scheduler's workers run the replicates"
    )
    assert "cannot reach the scheduler" in proc.stderr and "CPUs" not in proc.stderr


@pytest.mark.parametrize("name", sorted(p.name for p in (REPO / "studies").glob("*.toml")
                                        if not p.name.startswith("tune-")))  # (tuning studies: test_tune.py)
def test_every_shipped_study_is_valid(name):
    """Each study file under studies/ loads, and every point of it validates as ncs-des sweep would."""
    from ncs_des.runs.runner import validate
    from ncs_des.studies import load_study

    study = load_study(REPO / "studies" / name, validate)
    assert study.points and all(p.loaded.config.run.runs == study.config.replicates for p in study.points)
