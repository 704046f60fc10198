"""The HDF5 history a run writes: layout, snapshots, determinism, changes, killed runs."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from ncs_des import analysis as an
from ncs_des.config.loading import load
from ncs_des.plugins.hookspecs import hookimpl
from ncs_des.runs.build import execute

from helpers import cli, substitute

REPO = Path(__file__).resolve().parents[1]
WOODS1 = REPO / "scenarios" / "woods1.toml"
NONSTATIONARY = REPO / "scenarios" / "woods1-nonstationary.toml"

TRIALS = 350  # given by --set; the file says 300
EXPLOIT = 50
RUNS = 2
POP = 200
SNAP_EVERY = 100
PER_TRIAL = ("trial", "steps", "exploit", "mean_mu", "mean_match_size")


def tiny_text(src=WOODS1):
    t = src.read_text(encoding="utf-8")
    t = substitute(t, r"^trials = \d+", "trials = 300")
    t = substitute(t, r"^exploit_trials = \d+", f"exploit_trials = {EXPLOIT}")
    t = substitute(t, r"^runs = \d+", f"runs = {RUNS}")
    t = substitute(t, r"^population = \d+", f"population = {POP}")
    return t


OVERRIDES = ("--set", f"run.trials={TRIALS}", "--set", f"record.snapshot_every={SNAP_EVERY}")


@pytest.fixture(scope="module")
def hist(tmp_path_factory):
    """Histories of one tiny scenario: a and b identical runs, c with --jobs 2,
    d with another seed, e with --runs 1."""
    d = tmp_path_factory.mktemp("history")
    text = tiny_text()
    (d / "scen.toml").write_text(text, encoding="utf-8")
    variants = {
        "a": (),
        "b": (),
        "c": ("--jobs", "2"),
        "d": ("--set", "run.seed=2"),
        "e": ("--runs", "1"),
    }
    procs = {}
    for name, extra in variants.items():
        procs[name] = subprocess.Popen(
            [sys.executable, "-m", "ncs_des", "run", "scen.toml", "-o", f"{name}.h5", "--no-progress",
             *OVERRIDES, *extra],
            cwd=d, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )
        if name in ("b", "d"):  # at most two at once on two cores
            for p in procs.values():
                p.wait(timeout=180)
    for name, p in procs.items():
        out, err = p.communicate(timeout=180)
        assert p.returncode == 0, (name, err)
    return {"dir": d, "text": text, **{k: d / f"{k}.h5" for k in variants}}


def datasets(path, under="runs"):
    out = {}
    with h5py.File(path, "r") as f:
        def take(name, obj):
            if isinstance(obj, h5py.Dataset):
                out[name] = obj[()]
        f[under].visititems(take)
    return out


def run_attrs(path, i):
    with h5py.File(path, "r") as f:
        return {k: v for k, v in f[f"runs/{i}"].attrs.items()}


def assert_same_datasets(a, b):
    da, db = datasets(a), datasets(b)
    assert sorted(da) == sorted(db)
    assert len(da) > 20
    for name in da:
        assert da[name].dtype == db[name].dtype, name
        assert da[name].shape == db[name].shape, name
        assert da[name].tobytes() == db[name].tobytes(), name  # bit for bit (a NaN equals itself)


# ------------------------------------------------------------------- layout
@pytest.mark.slow
def test_root_layout(hist):
    with h5py.File(hist["a"], "r") as f:
        assert f.attrs["format"] == "ncs-des-history"
        assert int(f.attrs["format_version"]) == 3
        assert int(f.attrs["runs_planned"]) == RUNS
        assert f.attrs["world_kind"] == "grid" and f.attrs["tick_seconds"] == 1.0 and not f.attrs["actions_last"]
        assert f.attrs["optimal_steps"] == 1.6875
        plugins = json.loads(f.attrs["plugins"])
        assert plugins["stages"]["reinforce"]["plugin"] == "zcs_bucket_brigade" and plugins["observers"] == []
        assert isinstance(f["scenario"], h5py.Dataset)
        text = f["scenario"][()]
        text = text.decode("utf-8") if isinstance(text, bytes) else text
        assert text == hist["text"]
        resolved = json.loads(f["scenario_resolved"].asstr()[()])
    assert resolved["run"]["trials"] == TRIALS  # the --set override, not the file's 300
    assert resolved["record"]["snapshot_every"] == SNAP_EVERY
    assert resolved["run"]["exploit_trials"] == EXPLOIT
    assert resolved["learner"]["population"] == POP
    assert resolved["learner"]["beta"] == 0.9
    assert an.scenario_text(hist["a"]) == hist["text"]
    assert an.resolved_scenario(hist["a"]) == resolved


@pytest.mark.slow
def test_runs_and_trials(hist):
    with h5py.File(hist["a"], "r") as f:
        assert sorted(f["runs"]) == [str(i) for i in range(RUNS)]
        for i in range(RUNS):
            t = f[f"runs/{i}/trials"]
            for name in PER_TRIAL:
                assert name in t, name
            for name in t:
                ds = t[name]
                assert ds.ndim == 1 and ds.shape == (TRIALS,), name
            assert np.array_equal(t["trial"][()], np.arange(TRIALS))
            exploit = t["exploit"][()]
            expected = np.zeros(TRIALS, dtype=exploit.dtype)
            expected[-EXPLOIT:] = 1
            assert np.array_equal(exploit, expected)
            steps = t["steps"][()]
            assert steps.min() >= 1
            assert np.all((t["mean_mu"][()] >= 0) & (t["mean_mu"][()] <= 1))
            assert np.all(t["mean_match_size"][()] <= POP)
            assert np.all(t["mean_match_size"][()] > 0)
            g = f[f"runs/{i}"]
            assert bool(g.attrs["complete"]) is True
            assert float(g.attrs["wall_seconds"]) > 0
            assert int(g.attrs["trials_done"]) == TRIALS
            assert int(g.attrs["steps_total"]) == int(steps.sum())
            assert int(g.attrs["run_index"]) == i
            assert float(g.attrs["optimal_steps"]) == pytest.approx(1.6875)


@pytest.mark.slow
def test_snapshots(hist):
    with h5py.File(hist["a"], "r") as f:
        for i in range(RUNS):
            s = f[f"runs/{i}/snapshots"]
            # at the configured interval plus the final one
            assert list(s["trial"][()]) == [100, 200, 300, TRIALS]
            S = len(s["trial"])
            steps_total = int(f[f"runs/{i}"].attrs["steps_total"])
            cum = np.cumsum(f[f"runs/{i}/trials/steps"][()])
            assert list(s["step"][()]) == [int(cum[t - 1]) for t in s["trial"][()]]
            assert s["step"][-1] == steps_total
            for name in ("fitness", "mu", "psi", "omega", "hidden", "ids", "birth"):
                assert s[name].shape == (S, POP), name
            assert s["parents"].shape[:2] == (S, POP)
            for name in s["genes"]:
                assert s[f"genes/{name}"].shape[:2] == (S, POP), name
            ids, parents, birth = s["ids"][()], s["parents"][()], s["birth"][()]
            steps = s["step"][()]
            par = parents.reshape(S, POP, -1)
            for k in range(S):
                assert len(np.unique(ids[k])) == POP, f"run {i} snapshot {k}: duplicate ids"
                assert ids[k].min() >= 0
                assert np.all(birth[k] <= steps[k])
                # a parent is -1 or an older rule: its id was handed out before the child's
                p = par[k]
                ok = (p == -1) | ((p >= 0) & (p < ids[k][:, None]))
                assert ok.all(), f"run {i} snapshot {k}: parent ids that did not exist earlier"
                if k:
                    prev = dict(zip(ids[k - 1].tolist(), range(POP), strict=True))
                    for j, rid in enumerate(ids[k].tolist()):
                        if rid in prev:  # the same rule: lineage and birth unchanged
                            assert np.array_equal(par[k][j], par[k - 1][prev[rid]])
                            assert birth[k][j] == birth[k - 1][prev[rid]]
                        else:  # a newcomer since the last snapshot
                            assert birth[k][j] >= steps[k - 1]
                            assert rid > ids[k - 1].max()
            # the GA ran, so some rules descend from others
            assert (par[-1] >= 0).any()
    snap = an.snapshots(hist["a"], 0)
    assert snap["ids"].shape == (4, POP)


# -------------------------------------------------------------- determinism
@pytest.mark.slow
def test_same_seed_is_bit_identical(hist):
    assert_same_datasets(hist["a"], hist["b"])
    for i in range(RUNS):
        a, b = run_attrs(hist["a"], i), run_attrs(hist["b"], i)
        for clock in ("wall_seconds", "started", "finished"):  # the wall clock's, not the run's results
            a.pop(clock), b.pop(clock)
        assert a == b


@pytest.mark.slow
def test_jobs_do_not_change_the_history(hist):
    assert_same_datasets(hist["a"], hist["c"])
    with h5py.File(hist["c"], "r") as f:
        assert f.attrs["format"] == "ncs-des-history"
        assert all(bool(f[f"runs/{i}"].attrs["complete"]) for i in range(RUNS))
        assert not any(p.name.endswith(".partial.d") for p in hist["dir"].iterdir())


@pytest.mark.slow
def test_run_depends_only_on_scenario_and_index(hist):
    """Run 0 of a 1-run history equals run 0 of the 2-run one."""
    a, e = datasets(hist["a"], "runs/0"), datasets(hist["e"], "runs/0")
    assert sorted(a) == sorted(e)
    for name in a:
        assert a[name].dtype == e[name].dtype and a[name].tobytes() == e[name].tobytes(), name


@pytest.mark.slow
def test_other_seed_and_other_run_differ(hist):
    with h5py.File(hist["a"], "r") as fa, h5py.File(hist["d"], "r") as fd:
        assert not np.array_equal(fa["runs/0/trials/steps"][()], fd["runs/0/trials/steps"][()])
        assert not np.array_equal(fa["runs/0/trials/steps"][()], fa["runs/1/trials/steps"][()])
        assert json.loads(fd["scenario_resolved"].asstr()[()])["run"]["seed"] == 2


# ------------------------------------------------------- non-stationarity
class ChangeWatcher:
    name = "change-watcher"

    def __init__(self):
        self.world = None
        self.calls = []
        self.food = []  # food cell at the start of each trial's record
        self.corner = []  # content of cell (0, 0)
        self.trials = []

    @hookimpl
    def ncs_run_start(self, learner, world, run_index):
        self.world = world

    @hookimpl
    def ncs_change(self, learner, world, change, trial):
        self.calls.append((trial, change.kind, len(self.trials)))
        assert world is self.world

    @hookimpl
    def ncs_trial_end(self, learner, record):
        g = self.world.grid
        self.trials.append(record["trial"])
        self.food.append(tuple(int(v) for v in np.argwhere(g == 2)[0]))
        self.corner.append(int(g[0, 0]))


def test_changes_are_applied_once_at_their_trial(tmp_path):
    text = tiny_text(NONSTATIONARY) + '\n[[changes]]\nat_trial = 120\nkind = "set_cell"\ncell = [0, 0]\nto = "tree"\n'
    scen = tmp_path / "ns.toml"
    scen.write_text(text, encoding="utf-8")
    loaded = load(scen, ["run.trials=200", "run.exploit_trials=20", "learner.population=100", "changes.0.at_trial=80"])
    watch = ChangeWatcher()
    world, learner, env = execute(loaded, 0, [watch])
    # each change once, before its trial, i.e. after exactly at_trial trials finished
    assert watch.calls == [(80, "move_food", 80), (120, "set_cell", 120)]
    assert watch.trials == list(range(200))
    food = np.array(watch.food)
    assert (food[:80] == (1, 3)).all()  # woods1: top-right of the block
    assert (food[80:] == (1, 1)).all()  # moved to the top-left of the block
    assert watch.corner[:120] == [0] * 120 and watch.corner[120:] == [1] * 80
    g = world.grid
    assert g[1, 1] == 2 and g[1, 3] == 1  # swap: the tree took the food's old cell
    assert len(world.blank_cells) == 15


def test_change_recorded_in_history(tmp_path):
    (tmp_path / "ns.toml").write_text(tiny_text(NONSTATIONARY), encoding="utf-8")
    proc = cli(tmp_path, "run", "ns.toml", "-o", "ns.h5", "--no-progress", "--runs", "1",
               "--set", "changes.0.at_trial=150")
    assert proc.returncode == 0, proc.stderr
    assert an.change_trials(tmp_path / "ns.h5") == [150]
    assert an.trials(tmp_path / "ns.h5", "steps").shape == (1, 300)


def test_a_partial_history_before_its_first_flush_reads_as_runs_without_rows(tmp_path):
    """A run killed before its first flush leaves its folder and no rows: it
    reads as a run of 0 trials, and summary and plot still work."""
    from ncs_des.history.schema import run_folder
    from ncs_des.history.segments import RunWriter, write_root

    (tmp_path / "s.toml").write_text(tiny_text(), encoding="utf-8")
    loaded = load(tmp_path / "s.toml")
    partial = tmp_path / "k.h5.partial"
    partial.mkdir()
    write_root(partial, loaded, RUNS)
    RunWriter(run_folder(partial, 1), loaded.config.record, 299, attrs={"run_index": 1})
    assert an.run_indices(partial) == [1]
    assert an.trials(partial, "steps").shape == (1, 0)
    proc = cli(tmp_path, "summary", "k.h5.partial")
    assert proc.returncode == 0 and proc.stdout.startswith("runs: 1 (0 complete), trials: 0"), proc.stdout + proc.stderr
