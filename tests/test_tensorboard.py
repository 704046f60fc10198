"""The ``tensorboard`` observer and the run context observers get.

The event files are read back with TensorBoard's own loader
(``EventAccumulator``) and compared with the history's ``trials`` datasets,
value for value (TensorBoard keeps 32-bit floats); in a sweep every replicate
of every point has its own folder and its point's settings as hparams; a
scenario asking for the observer without tensorboardX is refused in one line;
and the example's CSV observer, named from the context, no longer writes the
same file for two points of a sweep.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np
import pytest

from ncs_des import analysis
from ncs_des.plugins.context import RunContext, StudyPoint

from helpers import assert_usage_error, cli

pytest.importorskip("tensorboardX")
event_accumulator = pytest.importorskip("tensorboard.backend.event_processing.event_accumulator")

REPO = Path(__file__).resolve().parents[1]
WOODS1 = REPO / "scenarios" / "woods1.toml"
PHOTOTAXIS = REPO / "scenarios" / "phototaxis.toml"
SMALL = ["run.trials=60", "run.exploit_trials=10", "learner.population=100"]
OBSERVE = 'record.observers=["tensorboard"]'
EVERY = "params.tensorboard.every=1"  # every trial (the default logs every 10th)


def scalars(folder: Path) -> dict[str, tuple[list[int], np.ndarray]]:
    """``{tag: (steps, values)}`` of the event files in ``folder``, as TensorBoard loads them."""
    acc = event_accumulator.EventAccumulator(str(folder), size_guidance={event_accumulator.SCALARS: 0})
    acc.Reload()
    return {tag: ([e.step for e in acc.Scalars(tag)], np.array([e.value for e in acc.Scalars(tag)], np.float32))
            for tag in acc.Tags()["scalars"]}


def sets(*pairs: str) -> list[str]:
    return [a for p in pairs for a in ("--set", p)]


@pytest.mark.slow  # 3.5-7 s of CPU: the fast tier's heaviest (reproduce/checks/suite-times.txt)
def test_the_events_hold_every_trial_of_the_history_in_a_folder_per_run(tmp_path):
    proc = cli(tmp_path, "run", str(WOODS1), "-o", "o.h5", "--no-progress", "--runs", "2",
               *sets(*SMALL, OBSERVE, EVERY))
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in (tmp_path / "o.tb").iterdir()) == ["run-0", "run-1"]
    for run in (0, 1):
        got = scalars(tmp_path / "o.tb" / f"run-{run}")
        assert set(got) == {"steps", "reward", "mean_fitness", "mean_mu", "mean_psi", "mean_omega", "mean_hidden",
                            "mean_match_size", "mean_action_size", "covers", "ga_events"}
        for tag, (steps, values) in got.items():
            assert steps == list(range(60)), tag
            want = analysis.trials(tmp_path / "o.h5", tag)[run].astype(np.float32)
            np.testing.assert_array_equal(values, want, err_msg=tag)
    # the two runs learnt differently: each folder holds its own run's values
    assert not np.array_equal(scalars(tmp_path / "o.tb" / "run-0")["steps"][1],
                              scalars(tmp_path / "o.tb" / "run-1")["steps"][1])


def test_every_nth_trial_into_the_folder_asked_for(tmp_path):
    proc = cli(tmp_path, "run", str(WOODS1), "-o", "o.h5", "--no-progress", "--runs", "1",
               *sets(*SMALL, OBSERVE, "params.tensorboard.every=7", 'params.tensorboard.dir="logs"'))
    assert proc.returncode == 0, proc.stderr
    assert not (tmp_path / "o.tb").exists()
    steps, values = scalars(tmp_path / "logs" / "o" / "run-0")["steps"]
    assert steps == list(range(0, 60, 7))
    np.testing.assert_array_equal(values, analysis.trials(tmp_path / "o.h5", "steps")[0][::7].astype(np.float32))


@pytest.mark.slow
def test_the_arena_logs_time_to_goal_bumps_timeouts_and_drops(tmp_path):
    proc = cli(tmp_path, "run", str(PHOTOTAXIS), "-o", "o.h5", "--no-progress", "--runs", "1",
               *sets("run.trials=8", "run.exploit_trials=2", OBSERVE, EVERY))
    assert proc.returncode == 0, proc.stderr
    got = scalars(tmp_path / "o.tb" / "run-0")
    for tag in ("time_to_goal", "reached", "bumps", "timeouts", "drops", "reward", "mean_mu"):
        np.testing.assert_array_equal(got[tag][1], analysis.trials(tmp_path / "o.h5", tag)[0].astype(np.float32))


STUDY = f"""\
scenario = "{WOODS1}"
replicates = 2
[set]
"run.trials" = 40
"run.exploit_trials" = 10
"learner.population" = 100
"record.observers" = ["tensorboard"]
"params.tensorboard.every" = 1
[grid]
"learner.tau" = [0.05, 0.2]
"""


def hparams(folder: Path) -> dict:
    """The hparams a run's folder records (TensorBoard's hparams plugin data)."""
    from tensorboard.plugins.hparams import plugin_data_pb2

    acc = event_accumulator.EventAccumulator(str(folder))
    acc.Reload()
    content = acc.PluginTagToContent("hparams")["_hparams_/session_start_info"]
    info = plugin_data_pb2.HParamsPluginData.FromString(content).session_start_info
    return {k: v.string_value or v.number_value for k, v in info.hparams.items()}


@pytest.mark.parametrize("how", [["--jobs", "1"], pytest.param(["--jobs", "2"], marks=pytest.mark.slow),
                                 pytest.param(["--dask", "--jobs", "2"], marks=pytest.mark.slow)],
                         ids=["here", "workers", "dask"])  # worker processes; a local Dask cluster (the same disk)
def test_each_replicate_of_each_point_has_its_folder_and_the_points_settings(tmp_path, how):
    if "--dask" in how:
        pytest.importorskip("distributed")
    (tmp_path / "study.toml").write_text(STUDY, encoding="utf-8")
    proc = cli(tmp_path, "sweep", "study.toml", "-o", "out", "--no-progress", *how)
    assert proc.returncode == 0, proc.stderr
    for number, tau in enumerate(("0.05", "0.2")):
        for run in (0, 1):
            folder = tmp_path / "out" / f"point-{number:03d}.tb" / f"run-{run}"
            steps = scalars(folder)["steps"][1]
            np.testing.assert_array_equal(
                steps, analysis.trials(tmp_path / "out" / f"point-{number:03d}.h5", "steps")[run].astype(np.float32))
            assert hparams(folder) == {"point": f"learner.tau = {tau}", "point_number": number, "learner.tau": tau}


def test_without_tensorboardx_the_run_is_one_line_naming_the_extra(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "tensorboardX", None)  # import tensorboardX: ImportError
    proc = cli(tmp_path, "run", str(WOODS1), "-o", "o.h5", "--no-progress", *sets(*SMALL, OBSERVE, EVERY))
    line = assert_usage_error(proc)
    assert "plugin 'tensorboard'" in line and "pip install 'ncs-des[track]'" in line, line
    assert list(tmp_path.iterdir()) == []


def test_bench_times_runs_with_the_observer_on_through_set(tmp_path, monkeypatch):
    """``ncs-des bench --set`` turns the observer on in the timed runs: each repetition logs every trial into a
    file of its own under ncs-des.tb/ (no history: a run without -o), the same run each time; without
    tensorboardX it is refused in one line before anything is timed or written."""
    proc = cli(tmp_path, "bench", "--trials", "20", "--population", "50", "--repeat", "2", *sets(OBSERVE, EVERY))
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines()[0].startswith(
        'ncs-des bench: Woods1, P=50, GA on (p=0.25), 20 trials, best of 2, --set record.observers=["tensorboard"], '
        '--set params.tensorboard.every=1; ')
    files = sorted((tmp_path / "ncs-des.tb" / "run-0").iterdir())
    assert len(files) == 2
    first, second = (scalars(f) for f in files)
    assert first["steps"][0] == list(range(20)) and (first["steps"][1] >= 1).all()
    assert set(first) == set(second)
    for tag in first:
        np.testing.assert_array_equal(first[tag][1], second[tag][1], err_msg=tag)  # the same seeded run twice
    arena = cli(tmp_path, "bench", "--arena", str(PHOTOTAXIS), "--trials", "2", "--repeat", "1",
                "--set", "params.tensorboard.every=2", *sets(OBSERVE))  # fmt: skip
    assert arena.returncode == 0, arena.stderr
    assert "--set params.tensorboard.every=2, --set record.observers" in arena.stdout.splitlines()[0]
    assert len(list((tmp_path / "ncs-des.tb" / "run-0").iterdir())) == 3
    monkeypatch.setitem(sys.modules, "tensorboardX", None)
    empty = tmp_path / "empty"
    empty.mkdir()
    line = assert_usage_error(cli(empty, "bench", "--trials", "20", "--repeat", "1", *sets(OBSERVE)))
    assert "plugin 'tensorboard'" in line and "pip install 'ncs-des[track]'" in line, line
    assert list(empty.iterdir()) == []


# ------------------------------------------------------------- the context of a run, for any observer
def test_the_context_names_a_file_beside_each_history():
    context = RunContext(1, Path("out/point-003.h5"), Path("out/point-003.h5.partial"), StudyPoint(3, "x", ()))
    assert context.beside(".tb") == Path("out/point-003.tb")
    assert RunContext(0).beside(".tb") is None
    assert RunContext(0).hparams == {}
    assert RunContext(0, point=StudyPoint(2, "p", (("learner.tau", "0.1"),))).hparams == {"learner.tau": "0.1"}


@pytest.fixture
def trial_log(monkeypatch):
    monkeypatch.syspath_prepend(str(REPO / "examples" / "ncs-plugin-example"))
    from ncs_plugin_example.observers import TrialLog

    yield TrialLog
    for name in [m for m in sys.modules if m.startswith("ncs_plugin_example")]:
        sys.modules.pop(name)


def test_the_example_csv_observer_writes_one_file_per_point_and_replicate(trial_log, tmp_path):
    """Two replicates of two points of a sweep: four files (they were two, each written twice)."""
    record = {"trial": 0, "steps": 4, "reward": 1000.0}
    for number in (0, 1):
        for run in (0, 1):
            out = tmp_path / f"point-{number:03d}.h5"
            log = trial_log(trial_log.Params())
            log.ncs_run_start(None, None, run, RunContext(run, out, out.with_name(out.name + ".partial"),
                                                          StudyPoint(number, "p", ())))
            log.ncs_trial_end(None, {**record, "steps": 10 * number + run})
            log.ncs_run_end(None, None, run)
    files = sorted(p.name for p in tmp_path.iterdir())
    assert files == [f"point-00{n}.trials-{r}.csv" for n in (0, 1) for r in (0, 1)]
    for number in (0, 1):
        for run in (0, 1):
            with open(tmp_path / f"point-00{number}.trials-{run}.csv", newline="") as f:
                assert [int(r["steps"]) for r in csv.DictReader(f)] == [10 * number + run]


def test_a_stopped_and_resumed_run_shows_each_trial_once(tmp_path):
    """A run that logged trials past its checkpoint (after trial 24) before it was lost; resumed,
    it marks trial 25 as a restart: TensorBoard's loader shows every trial once, with the history's values."""
    from ncs_des.config.loading import load
    from ncs_des.history.segments import write_root
    from ncs_des.runs.keeper import record_run

    loaded = load(WOODS1, [*SMALL, "run.runs=1", OBSERVE, EVERY, "record.checkpoint_every=10"])
    partial = tmp_path / "o.h5.partial"
    partial.mkdir()
    write_root(partial, loaded, 1)
    calls = []
    assert not record_run(loaded, 0, partial, stop_requested=lambda: calls.append(1) or len(calls) >= 25)
    # as a run killed after its checkpoint would have: trials 25 .. 29 logged (with other values), then lost
    from tensorboardX.proto.event_pb2 import Event
    from tensorboardX.proto.summary_pb2 import Summary
    from tensorboardX.record_writer import RecordWriter

    (first,) = (tmp_path / "o.tb" / "run-0").iterdir()
    lost = RecordWriter(str(first) + "x")  # read after the first file, before the resumed run's
    for trial in range(25, 30):
        lost.write(Event(step=trial, summary=Summary(value=[Summary.Value(tag="steps", simple_value=999.0)]))
                   .SerializeToString())
    lost.close()
    assert record_run(loaded, 0, partial)
    steps, values = scalars(tmp_path / "o.tb" / "run-0")["steps"]
    assert steps == list(range(60))
    from ncs_des.history.assemble import run_complete
    from ncs_des.runs.finish import finish

    assert run_complete(partial, 0)
    finish(partial, tmp_path / "o.h5")
    np.testing.assert_array_equal(values, analysis.trials(tmp_path / "o.h5", "steps")[0].astype(np.float32))


def test_by_default_every_tenth_trial_is_logged(tmp_path):
    """The default rate (``every = 10``: logging every trial costs more than 5% of bench's Woods1 trials)."""
    proc = cli(tmp_path, "run", str(WOODS1), "-o", "o.h5", "--no-progress", "--runs", "1", *sets(*SMALL, OBSERVE))
    assert proc.returncode == 0, proc.stderr
    steps, _ = scalars(tmp_path / "o.tb" / "run-0")["steps"]
    assert steps == [0, 10, 20, 30, 40, 50]
