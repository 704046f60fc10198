"""``[[changes]] at_time``: changes at simulated times, as scheduled events of the run's clock.

The kernel's part with hand-computed ticks (the ticker world of :mod:`timed_world`, one tick a
millisecond: action 1 moves a counter on at ``level`` a tick to the goal at 600); then a run's
history of the changes it fired, a run stopped and resumed against one in one go, replaying them,
the readers of older histories, and bad input.
"""

from __future__ import annotations

import contextlib
import json
from pathlib import Path

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from timed_world import SCENARIO, SetLevel, TickerConfig, TickerWorld

import ncs_des
from ncs_des import analysis as an
from ncs_des.analysis.rebuild import rebuild
from ncs_des.config.loading import load
from ncs_des.config.scenario import validate_scenario
from ncs_des.errors import HistoryError
from ncs_des.kernel.changes import NEVER, ChangeSchedule, replay
from ncs_des.kernel.outcomes import Cause
from ncs_des.kernel.simulation import Observers, Plan, Start, simulate
from ncs_des.kernel.world import World
from ncs_des.runs import runner
from ncs_des.worlds.registry import world_class

from helpers import assert_identical, cli, run_bad

REPO = Path(__file__).resolve().parents[1]


class Ctx:
    def __init__(self, action, controls=None):
        self.action, self.controls = action, controls
        self.match = self.action_set = ()


class Always:
    """Every decision ``action`` (with ``controls``), kept at every sample; what it saw is logged."""

    covers = ga_events = 0

    def __init__(self, world, action=1, controls=None):
        self.world, self.action, self.controls = world, action, controls
        self.samples: list[tuple[int, float]] = []  # (tick, level read) at each sample
        self.learnt: list[tuple] = []  # (cause, duration, world level) as each outcome was learnt from

    def decide(self, x, explore, trial, time):
        return Ctx(self.action, self.controls)

    def continue_action(self, ctx, x):
        self.samples.append((self.world.env.now, float(x[0])))
        return True

    def learn(self, ctx, outcome):
        self.learnt.append((outcome.cause, outcome.duration, self.world.level))

    def end_trial(self, ctx):
        pass

    def trial_fields(self):
        return {}


def at(seconds, level, **kw):
    return SetLevel(kind="set_level", at_time=seconds, level=level, **kw)


def before(trial, level):
    return SetLevel(kind="set_level", at_trial=trial, level=level)


def run(changes, trials=1, **cfg):
    """One run of the ticker (actions up to 5 s) with the agent always on action 1; ``(world, agent,
    announced, env)``: ``announced`` the change observer's (trial, index, time, level, world is the run's)."""
    world = TickerWorld(TickerConfig(start=0, max_action_ms=5000, **cfg))
    agent = Always(world)
    announced = []
    observers = Observers(change=lambda **kw: announced.append((kw["trial"], kw["index"], kw["time"],
                                                                kw["change"].level, kw["world"] is world)))
    env = simulate(world, agent, Plan(trials=trials, max_steps_per_trial=50), changes, observers)
    return world, agent, announced, env


# ------------------------------------------------------------------ the kernel
def test_a_change_mid_action_ends_the_stretch_at_its_tick_and_the_action_goes_on():
    # 150 ticks at level 1, then 450 at level 3: the goal at 300, not at 600; samples at 100 and 200 only
    world, agent, announced, env = run([at(0.15, 3)])
    assert [(t, n) for t, n, _, _ in world.acts] == [(0, 100), (100, 50), (150, 50), (200, 100)]
    assert {a for _, _, a, _ in world.acts} == {1}  # the same action throughout
    assert world.applied == [(150, 3)]
    assert agent.samples == [(100, 1.0), (200, 3.0)]  # no sample at the change: the continuation not asked
    assert agent.learnt == [(Cause.GOAL, 300, 3)]
    assert announced == [(0, 0, 0.15, 3, True)]
    assert env.now == 340  # the goal at 300 and its 40-tick turnaround


def test_without_timed_changes_the_stretches_are_as_before():
    world, agent, announced, env = run([before(0, 3)])
    assert [(t, n) for t, n, _, _ in world.acts] == [(0, 100), (100, 100)]  # 600 at level 3: the goal at 200
    assert world.applied == [(-1, 3)] and announced == [(0, 0, 0.0, 3, True)]  # before the trial's first act
    assert agent.learnt == [(Cause.GOAL, 200, 3)]


def test_the_controls_are_handed_on_after_a_change():
    world = TickerWorld(TickerConfig(start=0, controls=1))
    simulate(world, Always(world, controls=(0.25,)), Plan(trials=1), [at(0.15, 3)])
    assert [c for _, _, _, c in world.acts] == [(0.25,)] * 4


def test_a_change_at_a_samples_tick_applies_before_the_sample_reads_the_world():
    world, agent, _, _ = run([at(0.1, 2)])
    assert world.applied == [(100, 2)]
    assert agent.samples[0] == (100, 2.0)
    assert [(t, n) for t, n, _, _ in world.acts][:2] == [(0, 100), (100, 100)]  # no stretch split


def test_a_change_due_during_a_reflex_applies_when_it_is_over_before_the_learner_sees_the_outcome():
    # the goal at 600, its turnaround to 640: a change at 620 applies at 640, in trial 0
    world, agent, announced, env = run([at(0.62, 2)], trials=2)
    assert world.applied == [(640, 2)]
    assert agent.learnt[0] == (Cause.GOAL, 600, 2)  # applied before learn
    assert announced == [(0, 0, 0.64, 2, True)]
    # trial 1 starts at 640 at level 2: the goal 300 ticks later
    assert agent.learnt[1] == (Cause.GOAL, 300, 2)


def test_a_world_event_at_the_changes_tick_wins_and_the_change_follows_its_reflex():
    world, agent, announced, _ = run([at(0.6, 4)])
    assert agent.learnt == [(Cause.GOAL, 600, 4)]
    assert world.applied == [(640, 4)]
    assert [(t, n) for t, n, _, _ in world.acts][-1] == (500, 100)  # the stretch to 600 was not split


def test_changes_due_together_apply_in_the_order_they_came_due_then_in_file_order():
    # two in the turnaround (600-640): by time, whatever the file order
    world, _, announced, _ = run([at(0.63, 2), at(0.61, 3)])
    assert world.applied == [(640, 3), (640, 2)]
    assert [(i, t) for _, i, t, _, _ in announced] == [(1, 0.64), (0, 0.64)]
    # at the run's start, an at_time = 0 and an at_trial = 0 change: in file order
    for changes, levels in (([at(0.0, 2), before(0, 3)], [2, 3]), ([before(0, 3), at(0.0, 2)], [3, 2])):
        world, _, announced, _ = run(changes)
        assert [level for _, level in world.applied] == levels
        assert [(trial, time) for trial, _, time, _, _ in announced] == [(0, 0.0), (0, 0.0)]


def test_a_change_on_a_world_with_a_coarser_step_comes_at_the_first_whole_step_after_it():
    # steps of 30 ticks: the sample timer at 90, the change at 40 ends a stretch at 60
    world, agent, _, _ = run([at(0.04, 2)], step_ms=30)
    assert [(t, n) for t, n, _, _ in world.acts][:3] == [(0, 60), (60, 30), (90, 90)]
    assert world.applied == [(60, 2)]
    assert agent.samples[0] == (90, 2.0)


def test_a_change_in_a_later_trial_is_announced_with_that_trial():
    # trial 0: goal at 600, turnaround to 640; trial 1 from 640: a change at 700 (60 ticks in)
    world, agent, announced, _ = run([at(0.7, 2)], trials=2)
    assert world.applied == [(700, 2)]
    assert announced == [(1, 0, 0.7, 2, True)]
    assert agent.learnt[1] == (Cause.GOAL, 60 + 540 // 2, 2)


def test_the_schedule_of_a_resumed_run_leaves_out_what_fired_before_it():
    changes = [at(0.0, 1), before(2, 1), at(0.5, 1), at(0.7, 1), before(5, 1)]
    fresh = ChangeSchedule(changes, tick_seconds=0.001)
    assert fresh.timed and fresh.next_tick == 0
    resumed = ChangeSchedule(changes, after=3, now=500, tick_seconds=0.001)  # at_time 0.5 fired by tick 500
    assert resumed.next_tick == 700
    fired = []
    resumed.fire(TickerWorld(), 3, 10_000, lambda index, change, trial, now: fired.append((index, trial, now)))
    assert fired == [(3, 3, 10_000)] and resumed.next_tick == NEVER and not resumed.timed
    resumed.fire(TickerWorld(), 5, 10_000, lambda index, change, trial, now: fired.append((index, trial, now)))
    assert fired[-1] == (4, 5, 10_000)
    with pytest.raises(ValueError, match="tick_seconds"):
        ChangeSchedule([at(1.0, 2)])


def test_an_at_time_turns_into_ticks_by_rounding():
    schedule = ChangeSchedule([at(0.0004, 1), at(0.0006, 1), at(1e-6 * 12_345_678, 1)], tick_seconds=1e-6)
    assert [tick for tick, _, _ in schedule._timed] == [400, 600, 12_345_678]


def test_a_run_resumed_between_trials_applies_the_timed_changes_as_one_in_one_go():
    """The kernel's resume: a fresh world given the state after trial 0 and Start(1, now) goes on as
    the uninterrupted run, the change at the boundary's own tick (640) not applied again."""
    # trial 0: level 2 from 150, the goal at 375, its turnaround to 415, where the second change is due
    changes = [at(0.15, 2), at(0.415, 3), at(0.9, 1), before(2, 4)]
    whole, _, announced, env = run(changes, trials=4)
    first, _, head, env0 = run(changes, trials=1)
    assert env0.now == 415 and head == announced[:2] == [(0, 0, 0.15, 2, True), (0, 1, 0.415, 3, True)]
    again = TickerWorld(TickerConfig(start=0, max_action_ms=5000))
    again.load_state(first.save_state())
    agent = Always(again)
    tail: list = []
    observers = Observers(change=lambda **kw: tail.append((kw["trial"], kw["index"], kw["time"], kw["change"].level,
                                                           kw["world"] is again)))
    env1 = simulate(again, agent, Plan(trials=4, max_steps_per_trial=50), changes, observers, Start(1, env0.now))
    assert head + tail == announced
    assert env1.now == env.now
    assert first.applied + again.applied == whole.applied


def test_replay_takes_the_record_of_what_fired():
    changes = [before(0, 2), at(5.0, 3), before(4, 4)]
    world = TickerWorld()
    replay(world, changes, 3, fired=[(0, 0), (1, 2), (2, 4)])  # the timed one fired in trial 2
    assert world.applied == [(-1, 2), (-1, 3)]
    world = TickerWorld()
    replay(world, changes, 3)  # no record: the at_trial ones due only
    assert world.applied == [(-1, 2)]
    world = TickerWorld()
    replay(world, changes)  # every change (validation): the timed ones after the at_trial ones
    assert [level for _, level in world.applied] == [2, 4, 3]


def test_the_default_world_takes_no_timed_changes_nor_do_the_grid_gymnasium_and_robot_worlds():
    assert World.takes_timed_changes(None) is False
    for name in ("woods1.toml", "frozenlake.toml", "phototaxis-robot.toml"):
        cfg = load(REPO / "scenarios" / name).config.world
        assert world_class(cfg.kind).takes_timed_changes(cfg) is False, name


def test_a_scenarios_resolved_form_is_as_before_for_at_trial_changes():
    loaded = load(REPO / "scenarios" / "phototaxis-swap.toml")
    (change,) = json.loads(loaded.resolved_json())["changes"]
    assert change == {"kind": "swap_inputs", "at_trial": 350, "inputs": [0, 2]}


def one_run_each(changes, trials, head):
    """The ticker's whole run of ``trials`` and, in two, the first ``head`` trials and then the rest
    from the state and the clock after them: what each announced, in order."""
    whole, _, announced, env = run(changes, trials=trials)
    first, _, before_stop, stopped = run(changes, trials=head)
    again = TickerWorld(TickerConfig(start=0, max_action_ms=5000))
    again.load_state(first.save_state())
    after: list = []
    observers = Observers(change=lambda **kw: after.append((kw["trial"], kw["index"], kw["time"], kw["change"].level,
                                                            True)))
    end = simulate(again, Always(again), Plan(trials=trials, max_steps_per_trial=50), changes, observers,
                   Start(head, stopped.now))
    return announced, env.now, before_stop + after, end.now


@settings(max_examples=40, deadline=None)
@given(times=st.lists(st.integers(0, 2500), min_size=1, max_size=4), levels=st.lists(st.integers(1, 4), min_size=4,
                                                                                      max_size=4),
       trial_change=st.integers(0, 3), head=st.integers(1, 3))
def test_stopping_between_trials_and_resuming_changes_nothing(times, levels, trial_change, head):
    """Whatever the changes' times (ticks on the boundaries included), a run resumed between two trials
    applies each change once, when and where the run in one go does."""
    changes = [at(t / 1000, levels[i]) for i, t in enumerate(times)] + [before(trial_change, levels[-1])]
    announced, now, resumed, now_resumed = one_run_each(changes, 4, head)
    assert resumed == announced and now_resumed == now


# ------------------------------------------------------------------ runs and their histories
def scenario(folder: Path, changes: str, name="t.toml") -> Path:
    path = folder / name
    path.write_text(SCENARIO.format(changes=changes), encoding="utf-8")
    return path


def set_level(when: str, level: int) -> str:
    return f'[[changes]]\nkind = "set_level"\n{when}\nlevel = {level}\n'


def ran(folder: Path, name="t.toml", out="t.h5", *extra) -> Path:
    proc = cli(folder, "run", name, "-o", out, "--no-progress", *extra)
    assert proc.returncode == 0, proc.stderr
    return folder / out


def start_times(path, run_index: int) -> np.ndarray:
    return an.trials(path, "start_time", [run_index])[0].astype(np.int64)


def test_a_history_records_when_each_change_fired(tmp_path, ticker):
    scenario(tmp_path, set_level("at_time = 1.5", 2) + set_level("at_trial = 6", 3) + set_level("at_time = 30.0", 4))
    path = ran(tmp_path)
    for r in (0, 1):
        fired = an.changes_fired(path, r)
        starts = start_times(path, r)
        sim_end = h5py.File(path)["runs"][str(r)].attrs["sim_seconds"]
        order = fired["index"].tolist()
        assert order[:2] == [0, 1] and order.count(0) == order.count(1) == 1
        # the timed change: at 1.5 s, or later by at most a goal's turnaround (a reflex), in the trial then running
        t0, k0 = float(fired["time"][0]), int(fired["trial"][0])
        assert 1.5 <= t0 <= 1.54
        assert starts[k0] <= round(t0 * 1000) and (k0 + 1 == len(starts) or round(t0 * 1000) <= starts[k0 + 1])
        # the at_trial change: at the start of trial 6
        assert int(fired["trial"][1]) == 6 and float(fired["time"][1]) == starts[6] / 1000
        assert (2 in order) == (sim_end >= 30.0)  # the one at 30 s only if the run got that far
    with h5py.File(path) as f:
        group = f["runs/0/changes_fired"]
        assert sorted(group) == ["index", "time", "trial"]
        assert group["time"].attrs["units"] == "s" and group["index"].dtype == np.int64


@pytest.mark.slow
def test_a_stopped_and_resumed_run_is_the_run_in_one_go_with_a_change_at_the_boundary(tmp_path, ticker):
    """Run 0 stopped at the checkpoint after 4 trials, a timed change due at that very tick (it fired after
    trial 3's last action), and resumed: the history is bit for bit the uninterrupted one's."""
    from ncs_des.runs.keeper import record_run

    probe = ran(tmp_path, "t.toml", "probe.h5") if scenario(tmp_path, "") else None
    first = start_times(probe, 0)[4] // 2  # a change in one of the first four trials
    scenario(tmp_path, set_level(f"at_time = {first / 1000}", 3), "a.toml")
    boundary = int(start_times(ran(tmp_path, "a.toml", "a.h5"), 0)[4])
    changes = (set_level(f"at_time = {first / 1000}", 3) + set_level(f"at_time = {boundary / 1000}", 2)
               + set_level("at_trial = 6", 4))
    whole, part = tmp_path / "whole", tmp_path / "part"
    for folder in (whole, part):
        folder.mkdir()
        scenario(folder, changes)
    reference = ran(whole)
    fired = an.changes_fired(reference, 0)
    assert fired["index"].tolist()[:2] == [0, 1] and int(fired["trial"][1]) == 3
    assert float(fired["time"][1]) == boundary / 1000 == start_times(reference, 0)[4] / 1000
    with contextlib.chdir(part):
        loaded = ncs_des.load_scenario(Path("t.toml"))
        partial = runner.prepare(Path("t.h5"), loaded, force=False, resume=False)
        calls: list = []
        assert not record_run(loaded, 0, partial, stop_requested=lambda: calls.append(1) or len(calls) >= 4)
    assert (part / "t.h5.partial" / "runs" / "0" / "checkpoint.npz").is_file()
    assert an.changes_fired(part / "t.h5.partial", 0)["index"].tolist() == [0, 1]  # fired before the stop, kept
    assert cli(part, "run", "t.toml", "-o", "t.h5", "--no-progress", "--resume").returncode == 0
    assert_identical(part / "t.h5", reference)


def test_replaying_a_history_takes_the_trials_its_changes_fired_in(tmp_path, ticker):
    scenario(tmp_path, set_level("at_time = 2.0", 3) + set_level("at_trial = 6", 2))
    path = ran(tmp_path)
    for r in (0, 1):
        fired = an.fired_changes(path, r)
        levels = {0: 3, 1: 2}
        for k, trial in enumerate(an.snapshots(path, r)["trial"].tolist()):
            world, _, at_trial = rebuild(path, r, k)
            expected = [levels[i] for i, t in fired if t < trial]
            assert at_trial == trial and world.level == (expected[-1] if expected else 1)


def test_change_lines_of_timed_changes_are_the_trials_they_fired_in(tmp_path, ticker):
    scenario(tmp_path, set_level("at_time = 2.0", 3) + set_level("at_trial = 6", 2) + set_level("at_time = 35.9", 1))
    path = ran(tmp_path)
    with h5py.File(path) as f:
        assert max(f[f"runs/{r}"].attrs["sim_seconds"] for r in (0, 1)) < 35.9  # the last change never fired
    per_run = [int(an.changes_fired(path, r)["trial"][0]) for r in (0, 1)]
    assert [an.change_trials(path, r) for r in (0, 1)] == [[per_run[0], 6], [per_run[1], 6]]
    assert an.change_trials(path) == [min(per_run), 6]  # the lower middle of two
    from ncs_des.plotting.figures import mark_changes

    class Axes:
        lines: list = []

        def axvline(self, x, **kw):
            self.lines.append(x)

    with an.opened(path) as f:
        ax = Axes()
        mark_changes(ax, f, 1)
    assert ax.lines == sorted({per_run[1] - 0.5, 5.5})


def test_an_older_history_without_the_record_reads_its_at_trial_changes_as_fired(tmp_path):
    """A history from before changes_fired (the group deleted): the readers give what the run applied."""
    import shutil

    (tmp_path / "maze.txt").write_text("T.T.F\n.....\nT.T..\n", encoding="utf-8")
    (tmp_path / "m.toml").write_text(
        '[world]\nkind = "grid"\nmap = "maze.txt"\n[learner]\npopulation = 30\n[run]\ntrials = 30\nexploit_trials = 0\n'
        'runs = 1\nseed = 3\n[[changes]]\nkind = "set_cell"\nat_trial = 20\ncell = [2, 1]\nto = "tree"\n'
        '[[changes]]\nkind = "set_cell"\nat_trial = 10\ncell = [2, 3]\nto = "tree"\n'
        '[[changes]]\nkind = "set_cell"\nat_trial = 10\ncell = [1, 1]\nto = "tree"\n', encoding="utf-8")
    path = ran(tmp_path, "m.toml", "m.h5")
    recorded = an.changes_fired(path, 0)
    assert recorded["index"].tolist() == [1, 2, 0] and recorded["trial"].tolist() == [10, 10, 20]
    older = tmp_path / "older.h5"
    shutil.copy(path, older)
    with h5py.File(older, "a") as f:
        del f["runs/0/changes_fired"]
    rebuilt = an.changes_fired(older, 0)
    for key in ("index", "trial", "time"):
        assert rebuilt[key].dtype == recorded[key].dtype and np.array_equal(rebuilt[key], recorded[key]), key
    assert an.change_trials(older) == an.change_trials(path) == [20, 10, 10]
    assert an.summary(older)["changes"] == an.summary(path)["changes"]


def test_a_damaged_record_of_the_changes_fired_is_one_line(tmp_path, ticker):
    import shutil

    scenario(tmp_path, set_level("at_time = 1.0", 3))
    path = ran(tmp_path)
    bad = tmp_path / "bad.h5"
    shutil.copy(path, bad)
    with h5py.File(bad, "a") as f:
        del f["runs/0/changes_fired/index"]
        f["runs/0/changes_fired/index"] = np.array([5], dtype=np.int64)
    with pytest.raises(HistoryError, match=r"changes_fired/index names a change outside 0\.\.0"):
        an.changes_fired(bad, 0)
    with h5py.File(bad, "a") as f:
        del f["runs/0/changes_fired/index"]
        f["runs/0/changes_fired/index"] = np.array([0, 0], dtype=np.int64)
    with pytest.raises(HistoryError, match="the changes_fired arrays disagree"):
        an.open_history(bad)


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize(("changes", "sets", "says"), [
    (set_level("at_time = 36.001", 2), (), "changes.0.at_time: 36.001 s is beyond the run, which can never fire it: "
                                           "expected at most 36 s (12 trials of at most 3 s each)"),
    (set_level("at_trial = 2", 2), ("changes.0.at_time=40",), "changes.0.at_time: 40 s is beyond the run"),
    (set_level("at_time = 1e305", 2), (), "changes.0.at_time: 1e+305 s is beyond the run"),  # past every tick
    (set_level("at_time = 1.0\nat_trial = 2", 2), (), "changes.0.at_time: expected at_trial or at_time, not both"),
    (set_level("", 2), (), "changes.0.at_trial: missing: say when the change applies, at_trial (a 0-based trial) "
                           "or at_time (simulated seconds since the run began)"),
    (set_level("at_time = -1.0", 2), (), "changes.0.at_time: Input should be greater than or equal to 0"),
    (set_level("at_time = nan", 2), (), "changes.0.at_time: Input should be a finite number"),
    (set_level("at_time = inf", 2), (), "changes.0.at_time: Input should be a finite number"),
    (set_level("at_time = 1.0", 2), ("changes.0.at_time=1", "changes.0.at_trial=1"), "not both"),
    (set_level("at_time = 1.0", 2), ("world.timed=false",),
     'changes.0.at_time: world kind "ticker" applies changes between trials only (use at_trial)'),
])
def test_a_bad_at_time_is_one_line_naming_the_file_and_the_key(tmp_path, ticker, changes, sets, says):
    scenario(tmp_path, changes)
    line = run_bad(tmp_path, "t.toml", *(x for s in sets for x in ("--set", s)))
    assert line.startswith("ncs-des: error: t.toml"), line
    assert says in line, line


def test_set_turns_a_change_at_a_trial_into_one_at_a_time_and_back(tmp_path, ticker):
    scenario(tmp_path, set_level("at_trial = 2", 2) + set_level("at_time = 3.5", 3))
    loaded = load(tmp_path / "t.toml", ["changes.0.at_time=36", "changes.1.at_trial=4"])
    first, second = loaded.config.changes
    assert (first.at_trial, first.at_time, second.at_trial, second.at_time) == (None, 36.0, 4, None)
    assert cli(tmp_path, "validate", "t.toml", "--set", "changes.0.at_time=36").returncode == 0


def test_a_grid_world_refuses_at_time_in_a_real_process(tmp_path):
    proc = cli(REPO / "scenarios", "validate", "woods1-nonstationary.toml", "--set", "changes.0.at_time=10",
               process=True)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.strip().splitlines() == [
        'ncs-des: error: woods1-nonstationary.toml (with --set changes.0.at_time): changes.0.at_time: world kind '
        '"grid" applies changes between trials only (use at_trial)']


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(-1.0, 40.0), st.integers(-5, 50)))
def test_any_at_time_is_taken_or_refused_in_one_line(tmp_path_factory, ticker, value):
    folder = tmp_path_factory.mktemp("at")
    scenario(folder, set_level("at_trial = 1", 2))
    from ncs_des.config.overrides import format_value

    proc = cli(folder, "validate", "t.toml", "--set", f"changes.0.at_time={format_value(value)}")
    fits = np.isfinite(value) and value >= 0 and value / 0.001 <= 36_000.5 and round(value / 0.001) <= 36_000
    assert proc.returncode == (0 if fits else 2), proc.stderr
    assert "Traceback" not in proc.stderr
    if not fits:
        (line,) = proc.stderr.strip().splitlines()
        # (a problem loading finds names the --set key; one the world built finds, the file: as for every change)
        assert line.startswith(("ncs-des: error: t.toml (with --set changes.0.at_time): changes.0.at_time: ",
                                "ncs-des: error: t.toml: changes.0.at_time: ")), line


def test_validate_scenario_refuses_a_table_without_a_time():
    with pytest.raises(Exception, match="at_trial"):
        validate_scenario({"world": {"kind": "grid", "map": "woods1"}, "changes": [{"kind": "set_cell",
                                                                                    "cell": [1, 1], "to": "tree"}]})


def test_the_stepped_arena_refuses_at_time_naming_its_physics(tmp_path):
    proc = cli(REPO / "scenarios", "validate", "phototaxis-box-appears.toml", "--set", "world.physics=stepped")
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        'ncs-des: error: phototaxis-box-appears.toml (with --set world.physics): changes.0.at_time: world kind '
        '"arena" with physics = "stepped" applies changes between trials only (use at_trial, or world.physics = '
        '"events")']
    assert cli(REPO / "scenarios", "validate", "phototaxis-box-appears.toml").returncode == 0
