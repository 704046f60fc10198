"""Tuning studies: ``ncs-des tune`` with Optuna (seeded TPE, SQLite or journal storage in the folder),
resumed with more trials, trials pruned by the median pruner through a run's observer, each trial
the history ``ncs-des run`` writes; bad study files and changed studies refused in one line."""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from helpers import assert_identical, assert_usage_error, cli

optuna = pytest.importorskip("optuna")

REPO = Path(__file__).resolve().parents[1]
WOODS1 = REPO / "scenarios" / "woods1.toml"

STUDY = f"""\
trials = 3
seed = 7
scenario = "{WOODS1}"
replicates = 2
[set]
"run.trials" = 60
"run.exploit_trials" = 10
"learner.population" = 100
[search]
"learner.beta" = {{ low = 0.2, high = 0.9 }}
"learner.hidden" = {{ low = 1, high = 4 }}
"learner.tau" = {{ choices = [0.05, 0.1] }}
[objective]
metric = "exploit_steps"
direction = "minimize"
"""
PRUNED = STUDY + """\
[pruning]
every = 10
startup_trials = 1
warmup_blocks = 0
"""


def write(folder: Path, text: str = STUDY, name: str = "study.toml") -> str:
    (folder / name).write_text(text, encoding="utf-8")
    return name


def record(folder: Path) -> dict:
    return json.loads((folder / "study.json").read_text(encoding="utf-8"))


def trials_of(folder: Path) -> list[tuple]:
    """Each trial's (number, state, value, settings) as study.json records it."""
    return [(p["trial"], p["state"], p["value"], p["values"]) for p in record(folder)["points"]]


@pytest.mark.slow  # tuning runs (a few seconds)
def test_a_study_resumed_from_3_to_5_trials_is_the_study_run_to_5(tmp_path):
    """The same study file and seed: 3 trials, then --trials 5 in the same folder, gives the trials (settings,
    states, values) and histories of 5 trials at once; the sampler's seed is the study's and the trial's number."""
    write(tmp_path)
    first = cli(tmp_path, "tune", "study.toml", "-o", "a", "--no-progress")
    assert first.returncode == 0, first.stderr
    assert len(trials_of(tmp_path / "a")) == 3
    again = cli(tmp_path, "tune", "study.toml", "-o", "a", "--trials", "5", "--no-progress")
    assert again.returncode == 0, again.stderr
    straight = cli(tmp_path, "tune", "study.toml", "-o", "b", "--trials", "5", "--no-progress")
    assert straight.returncode == 0, straight.stderr
    a, b = trials_of(tmp_path / "a"), trials_of(tmp_path / "b")
    assert a == b and [t[0] for t in a] == [0, 1, 2, 3, 4] and {t[1] for t in a} == {"complete"}
    assert len({json.dumps(t[3], sort_keys=True) for t in a}) == 5  # five different settings
    for n in range(5):
        assert_identical(tmp_path / "a" / f"trial-{n:03d}.h5", tmp_path / "b" / f"trial-{n:03d}.h5")
    # the database is Optuna's own: it holds the same five trials and values
    study = optuna.load_study(study_name="ncs-des", storage=f"sqlite:///{tmp_path / 'a' / 'optuna.db'}")
    assert [(t.number, t.value) for t in study.trials] == [(t[0], t[2]) for t in a]
    # a third run with the same --trials has nothing to do
    same = cli(tmp_path, "tune", "study.toml", "-o", "a", "--trials", "5", "--no-progress")
    assert same.returncode == 0 and trials_of(tmp_path / "a") == a


@pytest.mark.slow  # tuning runs (a few seconds)
def test_a_trial_s_history_is_the_run_with_its_settings_and_its_value_the_mean_of_its_replicates(tmp_path):
    """Trial 0's history is, bit for bit, ``ncs-des run`` with the --set values study.json records; its value is
    the mean over its two runs of the mean exploit steps, computed here from the history's datasets."""
    write(tmp_path, STUDY.replace("trials = 3", "trials = 1"))
    assert cli(tmp_path, "tune", "study.toml", "-o", "t", "--no-progress").returncode == 0
    point = record(tmp_path / "t")["points"][0]
    sets = [w for o in point["overrides"] for w in ("--set", o)]
    assert point["overrides"][:3] == ["run.trials=60", "run.exploit_trials=10", "learner.population=100"]
    assert point["overrides"][-1] == "run.runs=2"
    run = cli(tmp_path, "run", str(WOODS1), *sets, "-o", "ref.h5", "--no-progress")
    assert run.returncode == 0, run.stderr
    assert_identical(tmp_path / "ref.h5", tmp_path / "t" / "trial-000.h5")
    with h5py.File(tmp_path / "ref.h5") as f:
        per_run = []
        for i in range(2):
            steps, exploit = f[f"runs/{i}/trials/steps"][()], f[f"runs/{i}/trials/exploit"][()]
            per_run.append(steps[exploit == 1].mean())
    assert point["value"] == pytest.approx(float(np.mean(per_run)), rel=0, abs=1e-12)


@pytest.mark.slow  # tuning runs (a few seconds)
def test_the_median_pruner_marks_trials_pruned_and_keeps_their_partial_histories(tmp_path):
    """With every = 10 and no warm-up, a trial is pruned where its block mean is worse than the finished
    trials' median at that step: it is marked pruned (study.json, index.csv, Optuna), its partial history
    is kept (the run stopped at a checkpoint), and the values it reported are its block means of steps."""
    write(tmp_path, PRUNED.replace("trials = 3", "trials = 6"))
    proc = cli(tmp_path, "tune", "study.toml", "-o", "p", "--no-progress")
    assert proc.returncode == 0, proc.stderr
    folder = tmp_path / "p"
    study = optuna.load_study(study_name="ncs-des", storage=f"sqlite:///{folder / 'optuna.db'}")
    states = [t.state.name.lower() for t in study.trials]
    assert states == [s for _, s, _, _ in trials_of(folder)]
    assert "pruned" in states and states[0] == "complete"
    index = (folder / "index.csv").read_text(encoding="utf-8").splitlines()
    for t in study.trials:
        partial = folder / f"trial-{t.number:03d}.h5.partial"
        history = folder / f"trial-{t.number:03d}.h5"
        if t.state.name == "PRUNED":
            assert partial.is_dir() and not history.exists()
            assert index[t.number + 1].split(",")[1:3] == ["pruned", ""]
            assert t.value is not None and record(folder)["points"][t.number]["value"] is None
            # the first values reported are the block means of its first run's steps, hand-computed from the history
            with _trials(partial, 0) as steps:
                for step, value in t.intermediate_values.items():
                    if step <= len(steps):
                        assert value == pytest.approx(float(steps[step - 10:step].mean()), rel=0, abs=1e-12)
            # pruned at its last step: worse than the median of the earlier finished trials there
            last = max(t.intermediate_values)
            others = [o.intermediate_values[last] for o in study.trials
                      if o.number < t.number and o.state.name == "COMPLETE" and last in o.intermediate_values]
            assert others and t.intermediate_values[last] > float(np.median(others))
        else:
            assert history.is_file() and not partial.exists()


class _trials:
    """The steps of run ``index`` of a partial history, as its reader assembles them (a context manager)."""

    def __init__(self, partial: Path, index: int):
        from ncs_des.history.reader import opened, run_groups, series

        self._cm = opened(partial)
        f = self._cm.__enter__()
        self.steps = np.asarray(series(dict(run_groups(f))[index], "steps"), dtype=np.float64)

    def __enter__(self):
        return self.steps

    def __exit__(self, *exc):
        return self._cm.__exit__(*exc)


@pytest.mark.slow  # tuning runs (a few seconds)
def test_summary_csv_compare_and_plot_of_a_tuning_folder(tmp_path):
    """summary DIR: the best trial and the top ten; --csv: a row per trial; compare DIR: a group per trial;
    plot DIR: the optimisation history and the importances as PNG files."""
    write(tmp_path, STUDY.replace("trials = 3", "trials = 4"))
    assert cli(tmp_path, "tune", "study.toml", "-o", "t", "--no-progress").returncode == 0
    trials = trials_of(tmp_path / "t")
    best = min(trials, key=lambda t: (t[2], t[0]))
    out = cli(tmp_path, "summary", "t")
    assert out.returncode == 0, out.stderr
    assert f"best: trial {best[0]}, {best[2]:.6g} (trial-{best[0]:03d}.h5)" in out.stdout
    assert "4 trials (4 complete)" in out.stdout and "top 4:" in out.stdout
    csv = cli(tmp_path, "summary", "t", "--csv").stdout.splitlines()
    assert csv[0] == "trial,state,objective,learner.beta,learner.hidden,learner.tau,file"
    assert len(csv) == 5 and csv[1].startswith(f"0,complete,{trials[0][2]}")
    compared = cli(tmp_path, "compare", "t", "--metric", "exploit_steps", "--csv")
    assert compared.returncode == 0, compared.stderr
    assert len(compared.stdout.splitlines()) == 1 + 4
    plotted = cli(tmp_path, "plot", "t")
    assert plotted.returncode == 0, plotted.stderr
    for name in ("t-optimisation-history.png", "t-importances.png"):
        assert (tmp_path / "t" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow  # tuning runs (a few seconds)
def test_the_journal_storage_resumes_too(tmp_path):
    """storage = "journal": the study is Optuna's journal file in the folder, resumed as the database is."""
    write(tmp_path, STUDY.replace("trials = 3", 'trials = 1\nstorage = "journal"'))
    assert cli(tmp_path, "tune", "study.toml", "-o", "j", "--no-progress").returncode == 0
    assert cli(tmp_path, "tune", "study.toml", "-o", "j", "--trials", "2", "--no-progress").returncode == 0
    folder = tmp_path / "j"
    assert (folder / "optuna.journal").is_file() and not (folder / "optuna.db").exists()
    assert [t[1] for t in trials_of(folder)] == ["complete", "complete"]


@pytest.mark.slow  # a tuning run each
@pytest.mark.parametrize("change, what", [
    (('"learner.beta" = { low = 0.2, high = 0.9 }', '"learner.beta" = { low = 0.3, high = 0.9 }'), "search space"),
    (('direction = "minimize"', 'direction = "maximize"'), "objective"),
    (("replicates = 2", "replicates = 3"), "number of replicates"),
    (('"learner.population" = 100', '"learner.population" = 120'), "[set]"),
    (("seed = 7", "seed = 8"), "seed"),
])  # fmt: skip
def test_a_changed_study_is_refused_in_one_line(tmp_path, change, what):
    write(tmp_path, STUDY.replace("trials = 3", "trials = 1"))
    assert cli(tmp_path, "tune", "study.toml", "-o", "t", "--no-progress").returncode == 0
    before = (tmp_path / "t" / "study.json").read_bytes()
    write(tmp_path, STUDY.replace("trials = 3", "trials = 1").replace(*change))
    line = assert_usage_error(cli(tmp_path, "tune", "study.toml", "-o", "t", "--trials", "2", "--no-progress"))
    assert f"holds a tuning study with another {what}" in line and "use another -o" in line
    assert (tmp_path / "t" / "study.json").read_bytes() == before


def test_a_sweep_folder_or_a_folder_of_other_files_is_refused(tmp_path):
    write(tmp_path)
    (tmp_path / "s").mkdir()
    (tmp_path / "s" / "study.json").write_text('{"points": []}', encoding="utf-8")
    assert "holds a sweep, not a tuning study" in assert_usage_error(cli(tmp_path, "tune", "study.toml", "-o", "s"))
    (tmp_path / "f").mkdir()
    (tmp_path / "f" / "notes.txt").write_text("mine", encoding="utf-8")
    assert "holds files but no study.json" in assert_usage_error(cli(tmp_path, "tune", "study.toml", "-o", "f"))


@pytest.mark.parametrize("change, words", [
    (('{ low = 0.2, high = 0.9 }', '{ low = 0.9, high = 0.2 }'), "must be below high"),
    (('{ low = 0.2, high = 0.9 }', '{ low = 0.2, high = 2.0 }'), "search 'learner.beta' at 2.0"),
    (('{ low = 0.2, high = 0.9 }', '{ low = 0.0, high = 0.9, log = true }'), "a log range needs low > 0"),
    (('{ low = 0.2, high = 0.9 }', '{ low = 0.2 }'), "a range needs low and high"),
    (('{ low = 0.2, high = 0.9 }', '{ choices = [0.5], low = 0.1, high = 0.2 }'), "either choices or a range"),
    (('metric = "exploit_steps"', 'metric = "steps"'), "not a per-run figure"),
    (('"learner.hidden"', '"run.runs"'), "run.runs is the study's replicates"),
    (('"learner.hidden"', '"learner.no_such_key"'), "learner.no_such_key"),
    (('direction = "minimize"', 'direction = "down"'), "direction"),
])  # fmt: skip
def test_a_bad_tuning_study_is_one_line_naming_the_key(tmp_path, change, words):
    write(tmp_path, STUDY.replace(*change))
    line = assert_usage_error(cli(tmp_path, "tune", "study.toml", "-o", "t"))
    assert "study.toml" in line and words in line, line
    assert not (tmp_path / "t").exists()


@pytest.mark.slow  # tuning runs (a few seconds)
def test_a_trial_whose_run_fails_is_marked_failed_and_the_study_stops_in_one_line(tmp_path):
    """A setting the run refuses (a covering that needs RBF rules, on MLP rules): one line naming the trial's
    history; the trial is marked failed in the database and study.json; run again, the study asks a new trial."""
    write(tmp_path, STUDY.replace('"learner.tau" = {{ choices = [0.05, 0.1] }}'.replace("{{", "{").replace("}}", "}"),
                                  '"learner.plugins.cover" = { choices = ["centred_random"] }'))
    line = assert_usage_error(cli(tmp_path, "tune", "study.toml", "-o", "t", "--no-progress"))
    assert line.startswith("ncs-des: error: trial-000.h5 run 0: covering 'centred_random' needs"), line
    assert [t[1] for t in trials_of(tmp_path / "t")] == ["fail"]
    study = optuna.load_study(study_name="ncs-des", storage=f"sqlite:///{tmp_path / 't' / 'optuna.db'}")
    assert [t.state.name for t in study.trials] == ["FAIL"]
    cli(tmp_path, "tune", "study.toml", "-o", "t", "--trials", "2", "--no-progress")
    assert [t[0] for t in trials_of(tmp_path / "t")] == [0, 1]


def test_pruning_a_figure_without_a_per_trial_series_is_refused(tmp_path):
    write(tmp_path, PRUNED.replace('metric = "exploit_steps"', 'metric = "final_mean_mu"'))
    line = assert_usage_error(cli(tmp_path, "tune", "study.toml", "-o", "t"))
    assert "has no per-trial series to report" in line


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(low=st.one_of(st.integers(-5, 5), st.floats(-5, 5, allow_nan=False)),
       high=st.one_of(st.integers(-5, 5), st.floats(-5, 5, allow_nan=False)),
       log=st.booleans(), step=st.one_of(st.none(), st.integers(1, 3), st.floats(0.01, 2)))
def test_any_range_is_a_distribution_or_a_one_line_refusal(low, high, log, step):
    """A [search] range either gives an Optuna distribution that samples within [low, high] or is refused as
    a pydantic error, never another exception."""
    from pydantic import ValidationError

    from ncs_des.studies.tune import Param

    try:
        param = Param(low=low, high=high, log=log, step=step)
    except ValidationError:
        return
    dist = param.distribution()
    trial = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=0)).ask({"x": dist})
    assert low <= trial.params["x"] <= high


def test_the_shipped_tuning_studies_load(tmp_path):
    """Each studies/tune-*.toml loads, and both ends of every searched range validate as a run would."""
    from ncs_des.runs.runner import validate
    from ncs_des.studies.tune import load_tune

    names = sorted((REPO / "studies").glob("tune-*.toml"))
    assert len(names) >= 2
    for path in names:
        t = load_tune(path, validate)
        assert t.config.trials >= 40 and t.config.search


def test_a_worker_s_tuning_report_is_checked():
    from ncs_des.plugins.context import TrialReport

    report = TrialReport("sqlite:///x.db", "ncs-des", 3, 10, "steps", 60, 1, 11)
    assert TrialReport.from_list(json.loads(json.dumps(report.as_list()))) == report
    for bad in ([], report.as_list()[:-1], [*report.as_list()[:2], True, *report.as_list()[3:]], "x"):
        with pytest.raises(ValueError, match="spec report"):
            TrialReport.from_list(bad)


@pytest.mark.slow
def test_trials_in_two_processes_are_the_trials_of_one(tmp_path):
    """--jobs 2: two trials at once, each in worker processes that report to the database; the same settings
    and histories as --jobs 1 (the sampler's seed is the trial's number; the pruner is off)."""
    write(tmp_path, STUDY.replace("trials = 3", "trials = 4"))
    one = cli(tmp_path, "tune", "study.toml", "-o", "one", "--no-progress")
    two = cli(tmp_path, "tune", "study.toml", "-o", "two", "--jobs", "2", "--no-progress", process=True)
    assert one.returncode == 0 and two.returncode == 0, two.stderr
    assert [t[3] for t in trials_of(tmp_path / "one")] == [t[3] for t in trials_of(tmp_path / "two")]
    for n in range(4):
        assert_identical(tmp_path / "one" / f"trial-{n:03d}.h5", tmp_path / "two" / f"trial-{n:03d}.h5")


@pytest.mark.slow
def test_pruning_reports_from_worker_processes(tmp_path):
    """--jobs 2 with the pruner: the runs' observers, in worker processes, report to the database and prune."""
    write(tmp_path, PRUNED.replace("trials = 3", "trials = 6"))
    proc = cli(tmp_path, "tune", "study.toml", "-o", "p", "--jobs", "2", "--no-progress", process=True)
    assert proc.returncode == 0, proc.stderr
    study = optuna.load_study(study_name="ncs-des", storage=f"sqlite:///{tmp_path / 'p' / 'optuna.db'}")
    assert all(t.intermediate_values for t in study.trials)
    assert {t.state.name for t in study.trials} <= {"COMPLETE", "PRUNED"}
    assert any(t.state.name == "PRUNED" for t in study.trials)


@pytest.mark.slow
def test_a_signal_stops_a_study_at_a_checkpoint_and_the_same_command_continues_it(tmp_path):
    """SIGINT while trial 0 runs: exit 130 and one line with the command; the trial is still running in the
    database; the same command resumes it from its checkpoint and the study ends as one never stopped."""
    longer = '"run.trials" = 3000\n"record.checkpoint_every" = 50'
    text = STUDY.replace("trials = 3", "trials = 2").replace('"run.trials" = 60', longer)
    write(tmp_path, text)
    proc = subprocess.Popen([sys.executable, "-m", "ncs_des", "tune", "study.toml", "-o", "s", "--no-progress"],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    partial = tmp_path / "s" / "trial-000.h5.partial" / "runs" / "0"
    deadline = 600.0
    start = time.monotonic()
    while not any(partial.glob("seg-*")) and time.monotonic() - start < deadline and proc.poll() is None:
        time.sleep(0.05)  # a bounded poll on state: the run's first segment on disk
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=600)
    assert proc.returncode == 130, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ncs-des: stopped by SIGINT: "), err
    assert lines[0].endswith("resume with: ncs-des tune study.toml -o s"), err
    study = optuna.load_study(study_name="ncs-des", storage=f"sqlite:///{tmp_path / 's' / 'optuna.db'}")
    assert [t.state.name for t in study.trials] == ["RUNNING"]
    again = cli(tmp_path, "tune", "study.toml", "-o", "s", "--no-progress")
    assert again.returncode == 0, again.stderr
    write(tmp_path, text, "study.toml")
    whole = cli(tmp_path, "tune", "study.toml", "-o", "w", "--no-progress")
    assert whole.returncode == 0
    assert trials_of(tmp_path / "s") == trials_of(tmp_path / "w")
    for n in range(2):
        assert_identical(tmp_path / "s" / f"trial-{n:03d}.h5", tmp_path / "w" / f"trial-{n:03d}.h5")
    assert not math.isnan(trials_of(tmp_path / "s")[0][2])


@pytest.mark.slow
def test_trials_on_a_local_dask_cluster_are_the_trials_of_the_process_pool(tmp_path):
    """--dask: the trials' runs on a LocalCluster of two workers, reporting to the pruner from there; the same
    trials, states and histories as --jobs 2 on processes."""
    pytest.importorskip("distributed")
    write(tmp_path, PRUNED.replace("startup_trials = 1", "startup_trials = 2"))
    pool = cli(tmp_path, "tune", "study.toml", "-o", "pool", "--jobs", "2", "--no-progress", process=True)
    dask = cli(tmp_path, "tune", "study.toml", "-o", "dask", "--dask", "--jobs", "2", "--no-progress", process=True)
    assert pool.returncode == 0 and dask.returncode == 0, dask.stderr
    assert trials_of(tmp_path / "pool") == trials_of(tmp_path / "dask")
    for t in trials_of(tmp_path / "pool"):
        if t[1] == "complete":
            assert_identical(tmp_path / "pool" / f"trial-{t[0]:03d}.h5", tmp_path / "dask" / f"trial-{t[0]:03d}.h5")


@pytest.mark.parametrize("points", ['"x"', '[{"file": 3}]', '[{"file": "a.h5", "values": {}, "state": "complete", '
                                    '"trial": 0, "value": "best"}]'])
def test_a_damaged_study_record_is_one_line_in_summary(tmp_path, points):
    """study.json is read as data, each trial's fields checked: a damaged one is one line naming the file."""
    (tmp_path / "t").mkdir()
    (tmp_path / "t" / "study.json").write_text(f'{{"kind": "tune", "points": {points}}}', encoding="utf-8")
    line = assert_usage_error(cli(tmp_path, "summary", "t"))
    assert "study.json" in line and "points" in line, line


@pytest.mark.slow  # two short runs
def test_exploit_reached_is_the_share_of_exploit_trials_paid_a_reward(tmp_path):
    """The per-run figure FrozenLake is tuned on, against the history's datasets: of the exploit trials, those
    whose reward is positive (the goal), per run; in Woods1, where every trial ends at food, 1."""
    from ncs_des.analysis.summary import per_run

    lake = REPO / "scenarios" / "frozenlake.toml"
    proc = cli(tmp_path, "run", str(lake), "-o", "f.h5", "--no-progress", "--runs", "2", "--set", "run.trials=120",
               "--set", "run.exploit_trials=40", "--set", "learner.population=200")
    assert proc.returncode == 0, proc.stderr
    with h5py.File(tmp_path / "f.h5") as f:
        expected = []
        for i in range(2):
            reward, exploit = f[f"runs/{i}/trials/reward"][()], f[f"runs/{i}/trials/exploit"][()]
            assert (exploit == 1).sum() == 40
            expected.append(float((reward[exploit == 1] > 0).sum()) / 40)
    assert [r["exploit_reached"] for r in per_run(tmp_path / "f.h5")] == expected
    proc = cli(tmp_path, "run", str(WOODS1), "-o", "w.h5", "--no-progress", "--runs", "1", "--set", "run.trials=60",
               "--set", "run.exploit_trials=10", "--set", "learner.population=100")
    assert proc.returncode == 0 and per_run(tmp_path / "w.h5")[0]["exploit_reached"] == 1.0


def test_without_optuna_tune_and_its_plot_are_one_line(tmp_path, monkeypatch):
    write(tmp_path)
    (tmp_path / "t").mkdir()
    (tmp_path / "t" / "study.json").write_text('{"kind": "tune", "points": []}', encoding="utf-8")
    monkeypatch.setitem(sys.modules, "optuna", None)
    for args in (("tune", "study.toml", "-o", "new"), ("plot", "t")):
        line = assert_usage_error(cli(tmp_path, *args))
        assert "needs Optuna, which is not installed (pip install 'ncs-des[tune]')" in line, line
    assert not (tmp_path / "new").exists()
