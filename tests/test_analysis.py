"""Reading histories back (ncs_des.analysis) and drawing them (ncs_des.plotting).

The histories here are small synthetic files written with h5py in the fixed
layout, with values chosen so every expected number can be worked out by hand.
"""

from __future__ import annotations

import json
import math

import h5py
import numpy as np
import pytest

from ncs_des import analysis as an
from ncs_des.errors import HistoryError
from ncs_des.plotting import figures as plotting

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

# Two runs of different length (run 1 was "killed" after 5 trials).
RUN0 = {
    "steps": [10, 8, 6, 4, 2, 2],
    "exploit": [0, 0, 0, 0, 1, 1],
    "mean_mu": [0.5, 0.4, 0.3, 0.3, 0.2, 0.2],
    "mean_match_size": [10, 20, 30, 40, 50, 60],
}
RUN1 = {
    "steps": [20, 10, 6, 4, 3],
    "exploit": [0, 0, 0, 0, 1],
    "mean_mu": [0.7, 0.6, 0.5, 0.4, 0.3],
    "mean_match_size": [5, 5, 5, 5, 100],
}

DTYPES = {"trial": np.int64, "steps": np.int64, "exploit": np.int8, "covers": np.int64, "ga_events": np.int64}


def write_history(path, runs, *, title="", changes=(), optimal=1.6875, complete=None, snapshots=None, fmt=True):
    """Write a history in the recorder's layout.

    ``runs`` maps run index -> {dataset name: per-trial values}; ``trial`` is
    added as 0..n-1.  ``snapshots`` maps run index -> {dataset path: array}.
    """
    resolved = {
        "title": title,
        "world": {"kind": "woods1"},
        "learner": {},
        "run": {"trials": 6, "exploit_trials": 2, "runs": len(runs), "seed": 1, "max_steps_per_trial": 100},
        "record": {},
        "changes": [{"at_trial": t, "kind": "move_food"} for t in changes],
    }
    complete = complete or {}
    snapshots = snapshots or {}
    with h5py.File(path, "w") as f:
        if fmt:
            f.attrs["format"] = "ncs-des-history"
            f.attrs["format_version"] = 1
        f.attrs["ncs_des_version"] = "0.1.0"
        f.attrs["versions"] = json.dumps({"numpy": np.__version__})
        f.attrs["scenario_path"] = "scenarios/test.toml"
        f.attrs["runs_planned"] = len(runs)
        f["scenario"] = f'title = "{title}"\n'
        f["scenario_resolved"] = json.dumps(resolved)
        for i, data in runs.items():
            g = f.create_group(f"runs/{i}")
            n = len(next(iter(data.values())))
            g.attrs.update(run_index=i, seed_entropy="123", spawn_key=f"({i},)", wall_seconds=0.5,
                           trials_done=n, steps_total=int(np.sum(data.get("steps", 0))),
                           complete=bool(complete.get(i, True)))
            if optimal is not None:
                g.attrs["optimal_steps"] = optimal
            t = g.create_group("trials")
            t["trial"] = np.arange(n, dtype=np.int64)
            for name, values in data.items():
                t[name] = np.asarray(values, dtype=DTYPES.get(name, np.float64))
            for key, values in snapshots.get(i, {}).items():
                g[f"snapshots/{key}"] = values
    return path


@pytest.fixture
def two_runs(tmp_path):
    return write_history(tmp_path / "woods.h5", {0: RUN0, 1: RUN1}, title="Woods1 test", changes=[3],
                         complete={1: False})


# ------------------------------------------------------------------ moving_average


def test_moving_average_hand_computed():
    np.testing.assert_allclose(an.moving_average([1, 2, 3, 4, 5], 3), [1, 1.5, 2, 3, 4])


def test_moving_average_rowwise_on_2d():
    x = np.array([[1, 2, 3, 4, 5], [10, 0, 10, 0, 10]], dtype=float)
    np.testing.assert_allclose(
        an.moving_average(x, 2), [[1, 1.5, 2.5, 3.5, 4.5], [10, 5, 5, 5, 5]]
    )


def test_moving_average_window_edges():
    x = [4.0, 2.0, 6.0]
    np.testing.assert_allclose(an.moving_average(x, 1), x)
    np.testing.assert_allclose(an.moving_average(x, 10), [4, 3, 4])  # running mean while short
    with pytest.raises(ValueError):
        an.moving_average(x, 0)


def test_mean_over_runs_ignores_padding():
    a = np.array([[1.0, 2.0, np.nan], [3.0, np.nan, np.nan]])
    out = an.mean_over_runs(a)
    np.testing.assert_allclose(out[:2], [2.0, 2.0])
    assert math.isnan(out[2])


# ------------------------------------------------------------------ trials and runs


def test_trials_nan_pads_shorter_run(two_runs):
    steps = an.trials(two_runs, "steps")
    assert steps.shape == (2, 6)
    assert steps.dtype == np.float64
    np.testing.assert_array_equal(steps[0], RUN0["steps"])
    np.testing.assert_array_equal(steps[1, :5], RUN1["steps"])
    assert math.isnan(steps[1, 5])
    np.testing.assert_array_equal(an.trials(two_runs, "steps", runs=[1])[0], RUN1["steps"])


def test_trial_names_lists_datasets(two_runs):
    assert an.trial_names(two_runs) == ["exploit", "mean_match_size", "mean_mu", "steps", "trial"]


def test_runs_sort_numerically(tmp_path):
    path = write_history(tmp_path / "many.h5", {i: {"steps": [i, i]} for i in range(11)})
    with h5py.File(path, "r") as f:
        assert list(f["runs"])[:3] == ["0", "1", "10"]  # what a string sort would give
    assert an.run_indices(path) == list(range(11))
    np.testing.assert_array_equal(an.trials(path, "steps")[:, 0], np.arange(11))


def test_unknown_run_is_history_error(two_runs):
    with pytest.raises(HistoryError, match="no run 7"):
        an.trials(two_runs, "steps", runs=[7])


# ------------------------------------------------------------------ scenario and snapshots


def test_scenario_text_resolved_and_changes(two_runs):
    assert an.scenario_text(two_runs) == 'title = "Woods1 test"\n'
    resolved = an.resolved_scenario(two_runs)
    assert resolved["title"] == "Woods1 test"
    assert resolved["run"]["exploit_trials"] == 2
    assert an.change_trials(two_runs) == [3]


def test_snapshots_flatten_genes(tmp_path):
    snap = {
        "trial": np.array([0, 5], dtype=np.int64),
        "step": np.array([0, 40], dtype=np.int64),
        "fitness": np.arange(6, dtype=float).reshape(2, 3),
        "parents": np.zeros((2, 3, 2), dtype=np.int64),
        "genes/w_in": np.ones((2, 3, 4)),
    }
    path = write_history(tmp_path / "snap.h5", {0: RUN0, 1: RUN1}, snapshots={0: snap})
    got = an.snapshots(path, 0)
    assert set(got) == set(snap)
    np.testing.assert_array_equal(got["trial"], [0, 5])
    np.testing.assert_array_equal(got["fitness"], snap["fitness"])
    assert got["genes/w_in"].shape == (2, 3, 4)
    assert got["parents"].shape == (2, 3, 2)
    assert an.snapshots(path, 1) == {}  # run 1 took none


def test_snapshots_empty_group_gives_empty_dict(tmp_path):
    empty = {"trial": np.zeros(0, dtype=np.int64), "fitness": np.zeros((0, 3))}
    path = write_history(tmp_path / "empty.h5", {0: RUN0}, snapshots={0: empty})
    assert an.snapshots(path, 0) == {}


# ------------------------------------------------------------------ summary


def test_summary_hand_computed(two_runs):
    s = an.summary(two_runs)
    assert s["runs"] == 2
    assert s["trials"] == 6
    assert s["complete_runs"] == 1
    assert s["optimal_steps"] == pytest.approx(1.6875)
    assert s["exploit_steps"] == pytest.approx((2.0 + 3.0) / 2)  # run 0: mean(2, 2); run 1: 3
    assert s["learning_steps_ma50"] == pytest.approx((7.0 + 10.0) / 2)  # mean(10,8,6,4), mean(20,10,6,4)
    assert s["final_mean_mu"] == pytest.approx((0.2 + 0.3) / 2)
    assert s["first_mean_mu"] == pytest.approx((0.5 + 0.7) / 2)
    assert s["mean_match_size"] == pytest.approx((25.0 + 5.0) / 2)  # learning trials only


def test_summary_windows_50_and_last_1000_learning(tmp_path):
    n_learn, n_exploit = 1200, 10
    n = n_learn + n_exploit
    run = {
        "steps": np.arange(n),
        "exploit": np.r_[np.zeros(n_learn), np.ones(n_exploit)],
        "mean_mu": np.full(n, 0.1),
        # first 200 learning trials 0, the last 1000 learning trials 1, exploit trials 999
        "mean_match_size": np.r_[np.zeros(200), np.ones(1000), np.full(n_exploit, 999.0)],
    }
    s = an.summary(write_history(tmp_path / "long.h5", {0: run}, optimal=None))
    assert s["learning_steps_ma50"] == pytest.approx(np.mean(np.arange(1150, 1200)))  # 1174.5
    assert s["mean_match_size"] == pytest.approx(1.0)
    assert s["exploit_steps"] == pytest.approx(np.mean(np.arange(1200, 1210)))
    assert math.isnan(s["optimal_steps"])


def test_summary_without_exploit_trials_is_nan(tmp_path):
    run = {"steps": [5, 5], "exploit": [0, 0], "mean_mu": [0.5, 0.5], "mean_match_size": [1, 1]}
    s = an.summary(write_history(tmp_path / "learn.h5", {0: run}))
    assert math.isnan(s["exploit_steps"])
    assert s["learning_steps_ma50"] == pytest.approx(5.0)
    text = an.format_summary(s)
    assert "exploit n/a" in text
    assert "learning 5.00" in text


def test_format_summary_names_the_numbers(two_runs):
    text = an.format_summary(an.summary(two_runs))
    assert len(text.splitlines()) >= 3
    assert "runs: 2 (1 complete), trials: 6" in text
    assert "learning 8.50" in text
    assert "exploit 2.50" in text
    assert "optimum 1.688" in text


def test_partial_history_reads_the_same(tmp_path):
    path = write_history(tmp_path / "run.h5.partial", {0: RUN0}, complete={0: False})
    assert an.run_indices(path) == [0]
    assert an.summary(path)["complete_runs"] == 0
    np.testing.assert_array_equal(an.trials(path, "steps")[0], RUN0["steps"])


# ------------------------------------------------------------------ errors


def test_missing_file_is_history_error(tmp_path):
    path = tmp_path / "nope.h5"
    with pytest.raises(HistoryError, match="nope.h5"):
        an.open_history(path)


def test_non_hdf5_file_is_history_error(tmp_path):
    path = tmp_path / "text.h5"
    path.write_text("not hdf5\n")
    with pytest.raises(HistoryError, match=r"text\.h5: not an HDF5 file"):
        an.summary(path)


def test_hdf5_without_format_attr_is_history_error(tmp_path):
    path = write_history(tmp_path / "plain.h5", {0: RUN0}, fmt=False)
    with pytest.raises(HistoryError, match=r"plain\.h5: not an ncs-des history"):
        an.run_indices(path)


def test_unknown_dataset_lists_available_names(two_runs):
    with pytest.raises(HistoryError) as err:
        an.trials(two_runs, "stpes")
    msg = str(err.value)
    assert "woods.h5" in msg
    assert "'stpes'" in msg
    assert "steps" in msg and "mean_mu" in msg
    assert "\n" not in msg


# ------------------------------------------------------------------ plotting


def _assert_png(path):
    data = path.read_bytes()
    assert len(data) > 1000
    assert data[:8] == PNG_MAGIC


def test_plot_history_writes_three_pngs(two_runs):
    written = plotting.plot_history(two_runs, window=2)
    assert [p.name for p in written] == ["woods-steps.png", "woods-mu.png", "woods-match.png"]
    for p in written:
        assert p.parent == two_runs.parent
        _assert_png(p)


def test_plot_history_partial_into_out_dir(tmp_path):
    path = write_history(tmp_path / "run.h5.partial", {0: RUN0, 1: RUN1}, changes=[2, 4])
    out = tmp_path / "figs"
    written = plotting.plot_history(path, out_dir=out)
    assert sorted(p.name for p in written) == ["run-match.png", "run-mu.png", "run-steps.png"]
    for p in written:
        assert p.parent == out
        _assert_png(p)


def test_steps_axis_clipped_linear():
    from matplotlib.figure import Figure

    ax = Figure().add_subplot()
    curve = np.r_[np.full(80, 500.0), np.full(920, 3.0)]  # huge early values, 8% of trials
    plotting._clip_steps(ax, [curve], 1.7)
    assert ax.get_yscale() == "linear"
    assert ax.get_ylim() == (0.0, 30.0)
    plotting._clip_steps(ax, [np.full(100, 60.0)])  # never learns: the axis still shows it
    assert ax.get_ylim() == pytest.approx((0.0, 72.0))


def test_plot_compare_writes_file(tmp_path, two_runs):
    other = write_history(tmp_path / "rbf.h5", {0: RUN1})
    out = plotting.plot_compare([two_runs, other], ["MLP", "RBF"], tmp_path / "cmp" / "cmp.png",
                                window=2, trials=4)
    assert out == tmp_path / "cmp" / "cmp.png"
    _assert_png(out)
    with pytest.raises(ValueError):
        plotting.plot_compare([two_runs], ["a", "b"], tmp_path / "bad.png")


def test_history_stem():
    assert plotting.history_stem("out/a.b.h5") == "a.b"
    assert plotting.history_stem("out/run.h5.partial") == "run"


def test_change_response_hand_computed(tmp_path):
    """Window 1 (no smoothing): steps 2,2,2 | 9,5,3,2.4,2 and mu rising to its peak at trial 5."""
    path = tmp_path / "c.h5"
    steps = [2, 2, 2, 9, 5, 3, 2.4, 2]
    mu = [0.1, 0.1, 0.1, 0.1, 0.2, 0.4, 0.3, 0.2]
    write_history(
        path, {0: {"steps": steps, "mean_mu": mu, "exploit": [0] * 8, "mean_match_size": [100.0] * 8}}, changes=[3]
    )
    c = an.change_response(path, 3, window=1)
    assert c["steps_before"] == 2 and c["steps_peak"] == 9 and c["peak_trial"] == 3
    assert c["recovered_trial"] == 6  # 2.4 <= 2 + 0.5 first at trial 6
    assert c["mu_before"] == pytest.approx(0.1) and c["mu_peak"] == pytest.approx(0.4) and c["mu_peak_trial"] == 5
    assert "change at trial 3" in an.format_summary(an.summary(path))


def test_change_response_not_recovered(tmp_path):
    path = tmp_path / "n.h5"
    write_history(path, {0: {"steps": [2, 2, 8, 8, 8], "mean_mu": [0.1] * 5, "exploit": [0] * 5}}, changes=[2])
    assert an.change_response(path, 2, window=1)["recovered_trial"] is None
