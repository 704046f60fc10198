"""Issue 25 section 11: a newcomer's rough edges in the reports, plots, tables, listings, help and the
Gymnasium surface.  Each test fails on the commit before the fixes (8ff5a0b).

The histories are real and small: Woods1, 1 run of 12 trials (the last 2 exploit), population 100,
snapshots every 5 trials; the arena, 1 run of 3 trials with every path and action logged."""

from __future__ import annotations

import csv
import io
import json
import re
import shutil
import warnings
from pathlib import Path

import gymnasium as gym
import h5py
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from matplotlib.figure import Figure

from ncs_des import analysis as an
from ncs_des.agent import AgentError, NCSAgent
from ncs_des.cli.main import main
from ncs_des.errors import NcsError
from ncs_des.kernel.world import World
from ncs_des.plotting import figures
from ncs_des.worlds.grid import GridWorld

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "scenarios"


def run_cli(capsys, *argv) -> tuple[int, str, str]:
    status = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return status, out, err


def short_run(tmp_path_factory, name: str, scenario: str, *sets: str) -> Path:
    """A one-run history of a shipped scenario with ``--set`` overrides, in a fresh folder."""
    out = tmp_path_factory.mktemp(name) / f"{name}.h5"
    args = [x for s in ("run.runs=1", *sets) for x in ("--set", s)]
    assert main(["run", str(SCENARIOS / scenario), "-o", str(out), "--no-progress", *args]) == 0
    return out


@pytest.fixture(scope="module")
def woods(tmp_path_factory) -> Path:
    return short_run(tmp_path_factory, "woods", "woods1.toml", "run.trials=12", "run.exploit_trials=2",
                     "learner.population=100", "record.snapshot_every=5")


@pytest.fixture(scope="module")
def arena(tmp_path_factory) -> Path:
    return short_run(tmp_path_factory, "arena", "phototaxis.toml", "run.trials=3", "learner.population=100",
                     "record.trajectory_every=1", "record.actions_every=1")


@pytest.fixture(scope="module")
def stepped_arena(tmp_path_factory) -> Path:
    """The arena history of the stepped physics (1 ms ticks), short trials."""
    return short_run(tmp_path_factory, "stepped", "phototaxis.toml", "run.trials=3", "learner.population=60",
                     "world.physics=stepped", "world.max_trial_seconds=20")


@pytest.fixture
def captured(monkeypatch) -> list:
    """The axes of every figure :mod:`ncs_des.plotting.figures` finishes, drawn."""
    seen = []
    original = figures.finish

    def finish(fig, ax, out, outside=False):
        path = original(fig, ax, out, outside)
        seen.append(ax)
        return path

    monkeypatch.setattr(figures, "finish", finish)
    return seen


# ------------------------------------------------------------------ summary


def test_summary_caps_its_windows_at_what_a_short_run_has(woods, capsys):
    s = an.summary(woods)
    assert (s["steps_window"], s["match_window"]) == (10, 10)  # 10 learning trials
    text = an.format_summary(s)
    assert "(10-trial moving average at the last learning trial)" in text
    assert "(last 10 learning trials)" in text
    assert "50-trial" not in text and "1000" not in text


def test_summary_names_the_worlds_own_goal(woods, tmp_path):
    assert World.goal_name == "goal" and GridWorld.goal_name == "food"
    with h5py.File(woods, "r") as f:
        assert f.attrs["goal_name"] == "food"

    class Exit(World):  # a third-party world whose trials end at an exit: no food
        kind = "corridor-exit"
        goal_name = "the exit"
        tick_seconds = 1.0

    from ncs_des.config.loading import load
    from ncs_des.history.segments import write_root

    write_root(tmp_path, load(SCENARIOS / "woods1.toml"), 1, world=Exit())
    with h5py.File(tmp_path / "root.h5", "r") as f:
        assert f.attrs["goal_name"] == "the exit"
    text = an.format_summary({**an.summary(woods), "goal_name": "the exit", "world_kind": "corridor-exit"})
    assert "steps to the exit: learning" in text and "food" not in text


# ------------------------------------------------------------------ bench


def test_bench_on_a_short_run_prints_no_nan_and_no_zero(capsys):
    status, out, err = run_cli(capsys, "bench", "--trials", "20", "--population", "50", "--repeat", "1")
    assert status == 0, err
    assert "nan" not in out and not re.search(r"best: 0 ", out), out
    assert "after trial 1000" not in out and "--trials above 1000" in out
    status, out, err = run_cli(capsys, "bench", "--repeat", "0")
    assert (status, out) == (2, "") and err == "ncs-des: error: bench --repeat: expected a whole number >= 1, got 0\n"
    status, _, err = run_cli(capsys, "bench", "--trials", "0")
    assert status == 2 and err.startswith("ncs-des: error: bench --trials: ") and err.count("\n") == 1


def test_bench_set_overrides_the_timed_scenario_after_the_options_and_names_its_keys(capsys):
    status, out, err = run_cli(capsys, "bench", "--trials", "20", "--population", "50", "--repeat", "1",
                               "--set", "learner.population=60", "--set", "run.trials=25")  # fmt: skip
    assert status == 0, err
    assert out.startswith("ncs-des bench: Woods1, P=60, GA on (p=0.25), 25 trials, best of 1, "
                          "--set learner.population=60, --set run.trials=25; pid ")  # fmt: skip
    status, out, err = run_cli(capsys, "bench", "--set", "run.trials=0")
    assert (status, out) == (2, "")
    assert err.startswith("ncs-des: error: bench (with --set run.trials): run.trials: ") and err.count("\n") == 1
    status, out, err = run_cli(capsys, "bench", "--set", 'record.observers=["nope"]')
    assert (status, out) == (2, "") and err.count("\n") == 1
    assert err.startswith("ncs-des: error: bench (with --set record.observers): record.observers.0: unknown observer")
    status, out, err = run_cli(capsys, "bench", "--set", "run.trials")
    assert (status, out) == (2, "")
    assert err == "ncs-des: error: --set 'run.trials': expected KEY=VALUE, e.g. --set run.trials=3000\n"


# ------------------------------------------------------------------ plots


def test_the_time_plot_is_0_based_and_marks_what_it_clips(arena, tmp_path, captured):
    figures.plot_history(arena, tmp_path)
    (time_ax,) = [ax for ax in captured if ax.get_ylabel().startswith("time to goal")]
    mean = next(line for line in time_ax.get_lines() if line.get_label() == "mean of 1 run")
    assert mean.get_xdata()[0] == 0 and len(mean.get_xdata()) == 3  # trial 0 at x = 0, as `trials` numbers it
    top = time_ax.get_ylim()[1]
    above = np.asarray(mean.get_ydata()) > top
    markers = [line for line in time_ax.get_lines() if line.get_marker() == "^"]
    if above.any():  # each point above the axis is on it as a triangle, and the legend says so
        assert sorted(np.concatenate([m.get_xdata() for m in markers])) == np.flatnonzero(above).tolist()
        assert "above the axis" in markers[0].get_label()
    # a curve forced above the top: marked
    fig, ax = figures.new_axes("t", "y")
    ax.set_ylim(0, 10)
    figures.mark_clipped(ax, [np.array([1.0, 50.0, 2.0, 70.0])], 10.0)
    (marks,) = ax.get_lines()
    assert marks.get_xdata().tolist() == [1, 3] and marks.get_label() == "2 curve points above the axis (up to 70)"


def test_the_arena_pictures_legend_is_off_the_path(arena, tmp_path, monkeypatch):
    from ncs_des.plotting.arena import plot_trajectory

    figs = []
    original = Figure.savefig
    monkeypatch.setattr(Figure, "savefig", lambda self, *a, **k: (figs.append(self), original(self, *a, **k))[1])
    plot_trajectory(arena, tmp_path / "a.png", 0, 0)
    (fig,) = figs
    ax = fig.axes[0]
    renderer = fig.canvas.get_renderer()
    legend, box = ax.get_legend().get_window_extent(renderer), ax.get_window_extent(renderer)
    assert not legend.overlaps(box), (legend, box)


def test_plot_of_a_study_folder_says_what_to_do_and_by_plots_carry_the_settings(woods, tmp_path, capsys, captured):
    study = tmp_path / "study"
    study.mkdir()
    shutil.copy(woods, study / "point-000.h5")
    shutil.copy(woods, study / "point-001.h5")
    overrides = ["run.trials=12", "learner.population=100"]
    points = [{"file": f"point-00{i}.h5", "values": {"learner.gamma": g},
               "overrides": [*overrides, f"learner.gamma={g}", "run.runs=1"]}
              for i, g in enumerate(["0.3", "0.7"])]  # fmt: skip
    (study / "study.json").write_text(json.dumps({"study": "s.toml", "replicates": 1, "points": points}))
    status, out, err = run_cli(capsys, "plot", study)
    assert status == 2 and out == "" and err.count("\n") == 1
    assert "a study folder: plot its points with --by KEY (grid keys: learner.gamma)" in err, err
    status, out, err = run_cli(capsys, "plot", study, "--by", "learner.gamma")
    assert status == 0, err
    steps = next(ax for ax in captured if ax.get_ylabel() == "steps to food")
    assert "run.trials = 12, learner.population = 100" in steps.get_title().replace("\n", " ")
    assert any(line.get_label().startswith("optimum 1.69") for line in steps.get_lines())
    assert any(p.get_label() == "exploit phase" for p in steps.patches)
    assert "12-trial moving average" in steps.get_title()  # not "50-trial" on a 12-trial run


# ------------------------------------------------------------------ tables and names


def test_trials_csv_has_no_float_noise(woods, arena, stepped_arena, capsys):
    from ncs_des.cli.main import _rounded

    assert _rounded(17.199999999999996, 3) == 17.2 and repr(_rounded(16.592592592592592, None)) == "16.5925926"
    # seconds to the tick: the maze's and the stepped arena's to 3 places at most, the event arena's 1 us tick to 6
    for history, places in ((woods, 3), (arena, 6), (stepped_arena, 3)):
        status, out, err = run_cli(capsys, "trials", history, "--slow", "0", "--csv")
        assert status == 0, err
        rows = list(csv.DictReader(io.StringIO(out)))
        assert rows
        for row in rows:
            for column, value in row.items():
                digits = value.replace("-", "").replace(".", "").lstrip("0")
                assert len(digits) <= 9, (column, value)
                if column == "time_s" or column.endswith("_s"):
                    assert len(value.partition(".")[2]) <= places, (column, value)


def test_rules_and_cells_name_a_snapshot_alike_and_take_both_forms(woods, capsys):
    heads = {}
    for command in ("cells", "rules"):
        for form in ("-1", "2"):
            status, out, err = run_cli(
                capsys, command, woods, "--snapshot", form, *(["--top", "1"] if command == "rules" else [])
            )
            assert status == 0, err
            heads[command, form] = out.splitlines()[0].split(":")[1].strip()
    assert {h.split(" (after")[0] for h in heads.values()} == {"run 0, snapshot 2"}, heads


def test_cells_and_one_history_summary_write_csv(woods, capsys):
    status, out, err = run_cli(capsys, "cells", woods, "--csv")
    assert status == 0, err
    rows = list(csv.DictReader(io.StringIO(out)))
    assert len(rows) == 16 and rows[0].keys() >= {"row", "col", "action", "match_size", "distance", "optimal"}  # Woods1
    status, out, err = run_cli(capsys, "summary", woods, "--csv")
    assert status == 0, err
    (row,) = list(csv.DictReader(io.StringIO(out)))
    assert row["runs"] == "1" and row["steps_window"] == "10" and row["goal_name"] == "food"
    assert float(row["learning_steps_ma50"]) == pytest.approx(an.summary(woods)["learning_steps_ma50"])


# ------------------------------------------------------------------ plugins and help


def test_plugins_prints_readable_types_and_the_world_kinds_keys(capsys):
    status, out, _ = run_cli(capsys, "plugins")
    assert status == 0
    assert "Annotated" not in out and max(map(len, out.splitlines())) <= 120
    assert re.search(r"params\.mlp\.weight_bounds +list of 2 floats = \[-1\.0, 1\.0\]", out)
    worlds = out.split("World kinds")[1]
    assert re.search(r"world\.speed +float > 0 = 0\.122", worlds)
    assert re.search(r"world\.reward +float > 0 = 1000\.0", worlds)
    assert re.search(r"world\.id +text = \(required\)", worlds)


@pytest.mark.parametrize("command", ["plot", "trials", "cells", "rules"])  # summary had one already
def test_the_history_positional_has_help(command, capsys):
    with pytest.raises(SystemExit) as done:
        main([command, "--help"])
    assert done.value.code == 0
    assert re.search(r"^  history +\S", capsys.readouterr().out, re.M)


def test_bench_seed_has_help(capsys):
    with pytest.raises(SystemExit):
        main(["bench", "--help"])
    assert re.search(r"--seed SEED +\S", capsys.readouterr().out)


# ------------------------------------------------------------------ Gymnasium


def test_the_maze_envs_declare_their_step_limit_and_truncate_once_there():
    import ncs_des  # noqa: F401 - registers

    for env_id, kwargs in (("ncs_des/Woods1-v0", {}), ("ncs_des/Maze-v0", {"map": "woods1"})):
        assert gym.spec(env_id).max_episode_steps == 10_000
        env = gym.make(env_id, **kwargs)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            check_env(env.unwrapped)
    assert gym.spec("ncs_des/Phototaxis-v0").max_episode_steps is None  # it truncates on simulated time
    env = gym.make("ncs_des/Woods1-v0")
    env.reset(seed=0, options={"cell": (0, 1)})  # the tree (1, 1) is south of it
    ends = []
    for step in range(1, 10_001):
        _, _, terminated, truncated, info = env.step(4)  # S, into the tree: the animat stays
        assert not terminated and info["cell"] == (0, 1)
        if truncated:
            ends.append(step)
    assert ends == [10_000]  # once, at the limit the env itself keeps (not earlier, not twice)


def test_act_twice_without_learn_is_refused():
    env = gym.make("FrozenLake-v1")
    agent = NCSAgent(SCENARIOS / "frozenlake.toml", env.observation_space, env.action_space)
    obs, _ = env.reset(seed=0)
    agent.act(obs)
    before = agent.learner.step_count
    with pytest.raises(AgentError, match="learn") as refused:
        agent.act(obs)
    assert isinstance(refused.value, NcsError) and agent.learner.step_count == before
    agent.learn(0.0, False, False)
    agent.act(obs)  # alternating again is fine
