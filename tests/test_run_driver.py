"""One run driver, and a run checked once (issue 26, H4).

A run of ``ncs-des run`` validates its scenario once, checks its output once
and builds its world once (and once per replicate); every driver of a learner
takes its decisions through :class:`ncs_des.kernel.trial.Trial`, and every
replicate runs through :func:`ncs_des.runs.build.run_replicate`.  The runner's
old names stay importable.
"""

from __future__ import annotations

import contextlib
from pathlib import Path

import numpy as np
import pytest

import ncs_des
import ncs_des.runs.runner as runner
import ncs_des.runs.validation as validation
from ncs_des.kernel.outcomes import Cause, Outcome, StepContext, step_outcome
from ncs_des.kernel.trial import Trial, TrialStats, perform_action
from ncs_des.runs.build import Replicate, build_run, execute, run_replicate
from ncs_des.worlds.grid import GridWorld

from helpers import assert_identical, in_process

MAZE = """\
[world]
kind = "grid"
map = "maze.txt"
[learner]
population = 60
[run]
trials = 40
exploit_trials = 10
runs = 2
seed = 3
[record]
snapshot_every = 20
flush_every = 10
checkpoint_every = 10
"""
MAZE_MAP = "T.T.F\n.....\nT.T..\n"


def write_maze(folder: Path) -> Path:
    (folder / "maze.txt").write_text(MAZE_MAP, encoding="utf-8")
    (folder / "m.toml").write_text(MAZE, encoding="utf-8")
    return folder / "m.toml"


@pytest.fixture
def counted(monkeypatch):
    """Counts of grid worlds built, scenario checks and output checks."""
    counts = {"worlds": 0, "checks": 0, "outputs": 0}
    built = GridWorld.from_config.__func__

    def from_config(cls, *args, **kwargs):
        counts["worlds"] += 1
        return built(cls, *args, **kwargs)

    check, check_output = validation.check, runner.check_output

    def counting_check(*args, **kwargs):
        counts["checks"] += 1
        return check(*args, **kwargs)

    def counting_output(*args, **kwargs):
        counts["outputs"] += 1
        return check_output(*args, **kwargs)

    monkeypatch.setattr(GridWorld, "from_config", classmethod(from_config))
    monkeypatch.setattr(validation, "check", counting_check)
    monkeypatch.setattr(runner, "check", counting_check)
    monkeypatch.setattr(runner, "check_output", counting_output)
    return counts


def test_a_run_is_checked_once_and_builds_its_world_once_and_once_per_replicate(tmp_path, counted):
    write_maze(tmp_path)
    assert in_process(tmp_path, "run", "m.toml", "-o", "k.h5", "--no-progress").returncode == 0
    assert counted == {"worlds": 1 + 2, "checks": 1, "outputs": 1}  # the scratch world, and one per replicate


def test_the_python_api_checks_once_too(tmp_path, counted):
    out = ncs_des.run(ncs_des.load_scenario(write_maze(tmp_path)), tmp_path / "k.h5")
    assert out.is_file() and counted == {"worlds": 1 + 2, "checks": 1, "outputs": 1}


def test_a_run_checked_for_another_output_is_checked_again(tmp_path, counted):
    loaded = ncs_des.load_scenario(write_maze(tmp_path))
    ready = runner.get_ready(validation.check(loaded, folder=tmp_path, root=True), tmp_path / "a.h5")
    runner.run_scenario(loaded, tmp_path / "b.h5", ready=ready)
    assert (tmp_path / "b.h5").is_file() and not (tmp_path / "a.h5").exists()
    assert counted["checks"] == 2 and counted["outputs"] == 2


def test_the_root_records_the_fresh_world_not_the_one_the_checks_changed(tmp_path):
    """A change that adds food changes the optimum; the root's is the fresh world's, as before."""
    from ncs_des.history.segments import world_attrs
    from ncs_des.kernel.changes import replay
    from ncs_des.worlds.registry import make_world

    scenario = write_maze(tmp_path)
    scenario.write_text(MAZE + '[[changes]]\nat_trial = 20\nkind = "set_cell"\ncell = [2, 1]\nto = "food"\n',
                        encoding="utf-8")  # fmt: skip
    loaded = ncs_des.load_scenario(scenario)
    world = make_world(loaded.config.world, loaded.base_dir, np.random.default_rng(0))
    fresh = world_attrs(world)
    replay(world, loaded.config.changes)
    assert world_attrs(world) != fresh  # (the case is one where it matters)
    assert validation.check(loaded, folder=tmp_path, root=True).root == fresh
    assert validation.check(loaded).root is None and validation.validate(loaded) is None
    assert in_process(tmp_path, "run", "m.toml", "-o", "k.h5", "--no-progress").returncode == 0
    import h5py

    with h5py.File(tmp_path / "k.h5", "r") as f:
        assert {k: f.attrs[k] for k in fresh} == fresh


def test_the_old_runner_names_are_still_importable():
    from ncs_des.runs.runner import (  # noqa: F401
        MARKER,
        Task,
        check_output,
        check_resumable,
        finish,
        input_files,
        prepare,
        remove,
        resume_state,
        run_scenario,
        run_tasks,
        validate,
    )

    assert runner.prepare.__module__ == "ncs_des.runs.prepare" and runner.Task.__module__ == "ncs_des.runs.task"


def test_run_replicate_is_the_driver_of_execute(tmp_path):
    loaded = ncs_des.load_scenario(write_maze(tmp_path), ["run.runs=1"])
    seen = []

    class Watch:
        name = "watch"

        @ncs_des.plugins.hookimpl
        def ncs_run_start(self, learner, world, run_index):
            seen.append("start")

        @ncs_des.plugins.hookimpl
        def ncs_trial_end(self, learner, record):
            seen.append(record["trial"])

        @ncs_des.plugins.hookimpl
        def ncs_run_end(self, learner, world, run_index):
            seen.append("end")

    replicate = build_run(loaded, 0, [Watch()])
    assert isinstance(replicate, Replicate)
    env = run_replicate(loaded, 0, replicate, started=lambda: seen.append("started"))
    assert seen == ["start", "started", *range(40), "end"] and env.now > 0
    world, learner, _ = execute(loaded, 0)
    assert np.array_equal(learner.pop.fitness, replicate.learner.pop.fitness)  # the same run, bit for bit


def test_run_replicate_ends_the_run_for_the_plugins_when_the_loop_raises(tmp_path):
    loaded = ncs_des.load_scenario(write_maze(tmp_path), ["run.runs=1"])
    ended = []

    class Boom:
        name = "boom"

        @ncs_des.plugins.hookimpl
        def ncs_trial_end(self, learner, record):
            raise RuntimeError("boom")

        @ncs_des.plugins.hookimpl
        def ncs_run_end(self, learner, world, run_index):
            ended.append(run_index)

    with pytest.raises(RuntimeError, match="boom"):
        run_replicate(loaded, 0, build_run(loaded, 0, [Boom()]))
    assert ended == [0]


class _Agent:
    """A learner stand-in counting what a Trial asks of it."""

    covers = ga_events = 0

    def __init__(self):
        self.calls = []

    def decide(self, x, explore, trial, trial_time):
        self.calls.append(("decide", trial, trial_time))
        ctx = StepContext(x, explore, 0, trial, trial_time)
        ctx.match = ctx.action_set = np.arange(2)
        ctx.action = 0
        return ctx

    def learn(self, ctx, outcome):
        self.calls.append(("learn", outcome.cause))

    def end_trial(self, ctx):
        self.calls.append(("end",))


def test_a_trial_caps_its_decisions_and_says_when_it_ended():
    agent = _Agent()
    trial = Trial(agent, 4, True, 0, max_steps=2)
    ctx = trial.decide(np.zeros(2))
    assert not trial.learn(ctx, Outcome(0.0, False, 3, Cause.ACTION_END))
    ctx = trial.decide(np.zeros(2))
    assert trial.learn(ctx, Outcome(1.0, False, 1, Cause.ACTION_END))  # the cap: truncated
    trial.end(ctx)
    assert agent.calls == [("decide", 4, 0), ("learn", Cause.ACTION_END), ("decide", 4, 3), ("learn", Cause.STEP_LIMIT),
                           ("end",)]  # fmt: skip
    assert trial.stats.steps == 2 and trial.stats.reward == 1.0 and trial.stats.causes[Cause.STEP_LIMIT] == 1


def test_a_trial_without_a_cap_ends_at_the_goal_or_a_truncation():
    trial = Trial(_Agent(), 0, False, 0)
    for _ in range(50):
        assert not trial.learn(trial.decide(np.zeros(2)), step_outcome(0.0, False, False))
    assert trial.learn(trial.decide(np.zeros(2)), step_outcome(0.0, False, True))
    assert Trial(_Agent(), 0, False, 0).learn(StepContext(None), step_outcome(5.0, True, True)) is True


def test_step_outcome_maps_gymnasium_flags_as_the_kernel_does():
    assert step_outcome(2.0, True, True) == Outcome(2.0, True, 1, Cause.GOAL)
    assert step_outcome(0.0, False, True) == Outcome(0.0, False, 1, Cause.STEP_LIMIT)
    assert step_outcome(0.0, False, False) == Outcome(0.0, False, 1, Cause.ACTION_END)


def test_perform_action_runs_a_lasting_action_to_its_end_without_a_learner():
    import simpy

    from ncs_des.worlds.arena import ArenaConfig, PhototaxisWorld

    world = PhototaxisWorld(ArenaConfig(kind="arena"))
    world.reset()
    stats, ctx = TrialStats(0, True, 0, None), StepContext(None)
    ctx.action = 0  # forward: to a bump or the action's time limit
    out = perform_action(simpy.Environment(), world, ctx, stats)
    assert out.cause in (Cause.BUMP, Cause.TIMEOUT, Cause.GOAL, Cause.STEP_LIMIT) and out.duration > 0
    assert stats.causes[Cause.SENSOR_SAMPLE] > 0 and stats.steps == 0  # the caller records the outcome
    stats.performed(out, ctx)
    assert stats.elapsed == out.duration and stats.steps == 1 and stats.causes[out.cause] >= 1


def test_a_resumed_cli_run_is_bit_identical(tmp_path):
    """Stopped at a checkpoint (run 0 through the one driver), then resumed: the same history as in one go."""
    from ncs_des.runs.keeper import record_run

    whole, part = tmp_path / "whole", tmp_path / "part"
    whole.mkdir(), part.mkdir()
    write_maze(whole), write_maze(part)
    assert in_process(whole, "run", "m.toml", "-o", "k.h5", "--no-progress").returncode == 0
    loaded = ncs_des.load_scenario(part / "m.toml")
    with contextlib.chdir(part):
        partial = runner.prepare(Path("k.h5"), ncs_des.load_scenario(Path("m.toml")), force=False, resume=False)
        calls = []
        assert not record_run(loaded, 0, partial, stop_requested=lambda: calls.append(1) or len(calls) >= 2)
    assert in_process(part, "run", "m.toml", "-o", "k.h5", "--no-progress", "--resume").returncode == 0
    assert_identical(part / "k.h5", whole / "k.h5")


def test_a_sweep_builds_each_points_world_once_and_once_per_replicate(tmp_path, counted):
    """The check of each point keeps its fresh world's attributes for its history's root, so a sweep builds
    no world beyond the check's and the replicates' (it built one more per point to write each root)."""
    import h5py

    maze = write_maze(tmp_path)
    study = f'title = "two"\nscenario = "{maze.name}"\nreplicates = 2\n[grid]\n"learner.tau" = [0.05, 0.1]\n'
    (tmp_path / "study.toml").write_text(study, encoding="utf-8")
    assert in_process(tmp_path, "sweep", "study.toml", "-o", "out", "--no-progress").returncode == 0
    assert counted["worlds"] == 2 * (1 + 2)  # per point: the check's world, then one per replicate
    assert in_process(tmp_path, "run", "m.toml", "-o", "k.h5", "--no-progress").returncode == 0
    with h5py.File(tmp_path / "out" / "point-000.h5", "r") as swept, h5py.File(tmp_path / "k.h5", "r") as ran:
        kept = ("world_kind", "goal_name", "tick_seconds", "actions_last", "optimal_steps")
        assert {k: swept.attrs[k] for k in kept if k in ran.attrs} == {k: ran.attrs[k] for k in kept if k in ran.attrs}
