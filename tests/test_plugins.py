"""Plugins: discovery through entry points, resolve(), the stage fast path, observers."""

from __future__ import annotations

import sys
import textwrap

import numpy as np
import pluggy
import pytest

from ncs_des.errors import ScenarioError
from ncs_des.plugins import hookimpl
from ncs_des.plugins.builtin import DEFAULTS
from ncs_des.plugins.manager import available_plugins, build_manager, resolve, stage_caller, stages_of
from ncs_des.plugins.selection import RouletteActionSelection
from ncs_des.runner import build_run, execute

from conftest import make_loaded

PLUGIN_SRC = textwrap.dedent(
    """
    from ncs_des.plugins import hookimpl


    class AlwaysNorth:
        name = "always_north"

        @hookimpl
        def ncs_select_action(self, learner, ctx):
            return 0
    """
)


def install(tmp_path, monkeypatch, module, source, dist, entry_points):
    """A module plus a fake installed distribution ``dist``-0.1 declaring ``entry_points``."""
    (tmp_path / f"{module}.py").write_text(source, encoding="utf-8")
    info = tmp_path / f"{dist}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist.replace('_', '-')}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[ncs_des.plugins]\n" + entry_points)
    sys.modules.pop(module, None)
    monkeypatch.syspath_prepend(str(tmp_path))


@pytest.fixture
def always_north(tmp_path, monkeypatch):
    install(tmp_path, monkeypatch, "my_ncs_plugin", PLUGIN_SRC, "my_ncs_plugin",
            "always_north = my_ncs_plugin:AlwaysNorth\n")
    yield
    sys.modules.pop("my_ncs_plugin", None)


class StepLog:
    """Observer: what every step chose and saw."""

    name = "step-log"

    def __init__(self):
        self.steps = []  # (trial, action, |[M]|, |[A]|, done)
        self.events = []  # ("step"|"trial_end"|"change"|"run_start"|"run_end", trial)
        self.records = []
        self.fitness_at_end = []
        self.changes = []

    @hookimpl
    def ncs_run_start(self, learner, world, run_index):
        self.events.append(("run_start", run_index))

    @hookimpl
    def ncs_step(self, learner, ctx):
        assert np.all(learner.pop.fitness >= 0)
        self.steps.append((ctx.trial, ctx.action, len(ctx.match), len(ctx.action_set), ctx.outcome.done))
        self.events.append(("step", ctx.trial))

    @hookimpl
    def ncs_trial_end(self, learner, record):
        self.records.append(dict(record))
        self.fitness_at_end.append(float(np.mean(learner.pop.fitness)))
        self.events.append(("trial_end", record["trial"]))

    @hookimpl
    def ncs_change(self, learner, world, change, trial):
        food = [tuple(int(v) for v in rc) for rc in np.argwhere(world.grid == 2)]
        self.changes.append((trial, change.kind, tuple(change.to), food))
        self.events.append(("change", trial))

    @hookimpl
    def ncs_run_end(self, learner, world, run_index):
        self.events.append(("run_end", run_index))


# ============================================================ entry points
def test_entry_point_plugin_is_listed(always_north):
    found = available_plugins()
    assert "always_north" in found
    plugin = found["always_north"]
    assert type(plugin).__name__ == "AlwaysNorth"  # the class was instantiated
    assert stages_of(plugin) == ["select_action"]
    assert "always_north" not in available_plugins(entry_points=False)


def test_entry_point_plugin_replaces_a_stage(always_north):
    loaded = make_loaded(
        learner={"population": 20, "plugins": {"select_action": "always_north"}},
        run={"trials": 3, "max_steps_per_trial": 15},
    )
    log = StepLog()
    world, learner, env = execute(loaded, 0, [log])
    assert type(learner.pm.get_plugin("always_north")).__name__ == "AlwaysNorth"
    assert learner.pm.get_plugin("roulette") is None
    assert {a for _, a, *_ in log.steps} == {0}
    # Moving north only reaches the food (1,3) from (2,3), which is a tree: every
    # trial runs to the step limit.
    assert len(log.steps) == learner.step_count == 45
    assert [r["steps"] for r in log.records] == [15, 15, 15]
    assert [r["reward"] for r in log.records] == [0.0, 0.0, 0.0]
    assert env.now == 45


MODULE_PLUGIN_SRC = textwrap.dedent(
    """
    from ncs_des.plugins import hookimpl


    @hookimpl
    def ncs_select_action(learner, ctx):
        return 0
    """
)


def test_module_entry_point_plugin_builds_and_runs(tmp_path, monkeypatch):
    install(tmp_path, monkeypatch, "ncs_north_mod", MODULE_PLUGIN_SRC, "ncs_north_mod", "north_mod = ncs_north_mod\n")
    try:
        found = available_plugins()
        assert stages_of(found["north_mod"]) == ["select_action"]
        loaded = make_loaded(learner={"plugins": {"select_action": "north_mod"}}, run={"trials": 1, "max_steps_per_trial": 5})
        log = StepLog()
        execute(loaded, 0, [log])
        assert [s[1] for s in log.steps] == [0] * 5
    finally:
        sys.modules.pop("ncs_north_mod", None)


def test_broken_entry_point_is_reported_when_chosen(tmp_path, monkeypatch):
    install(tmp_path, monkeypatch, "broken_ncs_plugin", "raise ImportError('boom')\n", "broken_ncs_plugin",
            "broken = broken_ncs_plugin:Nothing\n")
    try:
        found = available_plugins()  # does not raise
        assert "broken" in found
        with pytest.raises(ScenarioError, match=r"learner.plugins.cover: plugin 'broken' failed to load .*boom"):
            resolve({"cover": "broken"}, found)
        # unchosen, it does not stop a run from building
        build_run(make_loaded(), 0)
    finally:
        sys.modules.pop("broken_ncs_plugin", None)


# ================================================================== resolve
def test_unknown_plugin_names_key_and_lists_available():
    with pytest.raises(ScenarioError) as info:
        resolve({**DEFAULTS, "select_action": "nope"}, available_plugins(entry_points=False))
    msg = str(info.value)
    assert msg.startswith("learner.plugins.select_action:")
    assert "'nope'" in msg
    assert "available: roulette" in msg


def test_unknown_plugin_through_build_run(always_north):
    loaded = make_loaded(learner={"plugins": {"select_action": "nope"}})
    with pytest.raises(ScenarioError, match=r"learner\.plugins\.select_action: .*'nope'.*always_north, roulette"):
        build_run(loaded, 0)


def test_plugin_of_another_stage_is_refused():
    with pytest.raises(ScenarioError, match=r"learner.plugins.cover: unknown plugin 'roulette'.*available: centred_random, random_matching"):
        resolve({"cover": "roulette"}, available_plugins(entry_points=False))
    with pytest.raises(ScenarioError, match=r"learner.plugins.bogus: unknown stage"):
        resolve({"bogus": "roulette"}, available_plugins(entry_points=False))


class TwoStage:
    name = "two_stage"

    @hookimpl
    def ncs_select_action(self, learner, ctx):
        return 0

    @hookimpl
    def ncs_select_parents(self, learner, n):
        return np.zeros(n, dtype=np.int64)


def test_plugin_with_two_stages_chosen_for_one_is_refused():
    plugins = {**available_plugins(entry_points=False), "two_stage": TwoStage()}
    assert stages_of(plugins["two_stage"]) == ["select_action", "select_parents"]
    with pytest.raises(ScenarioError) as info:
        resolve({**DEFAULTS, "select_action": "two_stage"}, plugins)
    msg = str(info.value)
    assert "learner.plugins.select_action" in msg
    assert "'two_stage' also implements stage 'select_parents'" in msg
    assert "'fitness_roulette'" in msg


def test_plugin_with_two_stages_chosen_for_both_is_registered_once():
    plugins = {**available_plugins(entry_points=False), "two_stage": TwoStage()}
    chosen = resolve({**DEFAULTS, "select_action": "two_stage", "select_parents": "two_stage"}, plugins)
    assert chosen["select_action"] is chosen["select_parents"] is plugins["two_stage"]
    pm = build_manager(chosen)
    assert len(pm.get_plugins()) == len(DEFAULTS) - 1
    assert len(pm.hook.ncs_select_action.get_hookimpls()) == 1
    assert len(pm.hook.ncs_select_parents.get_hookimpls()) == 1


# =========================================================== fast stage path
def test_stage_caller_single_implementation_is_the_function(build):
    _, pm, learner = build()
    plugin = pm.get_plugin("roulette")
    assert isinstance(plugin, RouletteActionSelection)
    fn = stage_caller(pm, "ncs_select_action")
    assert fn == plugin.ncs_select_action
    assert not isinstance(fn, pluggy.HookCaller)
    assert learner._select_action == plugin.ncs_select_action


class CtxOnly:
    """Implements ncs_select_action with a subset of the spec's arguments."""

    name = "ctx_only"

    @hookimpl
    def ncs_select_action(self, ctx):
        return 7 if ctx.explore else 6


def test_stage_caller_passes_only_the_arguments_an_impl_takes():
    pm = build_manager({"select_action": CtxOnly()})
    call = stage_caller(pm, "ncs_select_action")
    from ncs_des.kernel.events import StepContext

    assert call(learner=object(), ctx=StepContext(explore=True)) == 7
    assert call(learner=object(), ctx=StepContext(explore=False)) == 6


class NewStyleCounter:
    name = "counter"

    def __init__(self):
        self.calls = 0

    @hookimpl(wrapper=True)
    def ncs_select_action(self, learner, ctx):
        self.calls += 1
        action = yield
        assert 0 <= action < 8
        return action


class OldStyleCounter:
    name = "counter"

    def __init__(self):
        self.calls = 0

    @hookimpl(hookwrapper=True)
    def ncs_select_action(self, learner, ctx):
        self.calls += 1
        outcome = yield
        assert 0 <= outcome.get_result() < 8


@pytest.mark.parametrize("counter_cls", [NewStyleCounter, OldStyleCounter])
def test_wrapper_keeps_the_pluggy_path_and_runs(counter_cls):
    counter = counter_cls()
    log = StepLog()
    loaded = make_loaded(learner={"population": 30}, run={"trials": 4, "max_steps_per_trial": 40})
    world, learner, _ = execute(loaded, 0, [counter, log])
    assert learner._select_action is learner.pm.hook.ncs_select_action
    assert isinstance(learner._select_action, pluggy.HookCaller)
    assert learner._reinforce == learner.pm.get_plugin("zcs_bucket_brigade").ncs_reinforce  # others stay fast
    assert counter.calls == learner.step_count == len(log.steps) > 4
    # the wrapped path chooses exactly what the fast path chooses (same seed)
    plain = StepLog()
    execute(loaded, 0, [plain])
    assert [s[1] for s in plain.steps] == [s[1] for s in log.steps]


def test_wrapper_alone_keeps_the_pluggy_path():
    pm = build_manager({}, observers=[NewStyleCounter()])
    assert stage_caller(pm, "ncs_select_action") is pm.hook.ncs_select_action


# ================================================================ observers
RECORD_KEYS = {
    "trial", "steps", "reward", "exploit", "mean_mu", "mean_match_size", "mean_action_size", "covers",
    "ga_events", "mean_fitness", "mean_hidden", "mean_psi", "mean_omega", "start_time", "duration",
}


def test_trial_end_records_and_change_hook():
    changes = [{"at_trial": 3, "kind": "move_food", "to": [1, 1], "vacated": "swap"}]
    loaded = make_loaded(
        learner={"population": 40},
        run={"trials": 6, "exploit_trials": 2, "max_steps_per_trial": 30},
        changes=changes,
    )
    log = StepLog()
    world, learner, env = execute(loaded, 0, [log])

    # one record per trial, in order, with the documented keys
    assert [r["trial"] for r in log.records] == [0, 1, 2, 3, 4, 5]
    for r in log.records:
        assert RECORD_KEYS <= set(r)
    assert [r["exploit"] for r in log.records] == [0, 0, 0, 0, 1, 1]
    assert log.records[4]["ga_events"] == 0 and log.records[5]["ga_events"] == 0

    # each record agrees with what the steps showed
    start = 0
    for t, r in enumerate(log.records):
        steps = [s for s in log.steps if s[0] == t]
        assert r["steps"] == len(steps) <= 30
        done = steps[-1][4]
        assert all(not s[4] for s in steps[:-1])
        assert r["reward"] == (1000.0 if done else 0.0)
        assert len(steps) == 30 or done
        assert r["mean_match_size"] == pytest.approx(np.mean([s[2] for s in steps]))
        assert r["mean_action_size"] == pytest.approx(np.mean([s[3] for s in steps]))
        assert r["start_time"] == start and r["duration"] == len(steps)  # a grid move is one tick
        start += len(steps)
        assert r["mean_fitness"] == pytest.approx(log.fitness_at_end[t])
        assert r["covers"] >= 0
    assert env.now == start == learner.step_count
    assert sum(r["ga_events"] for r in log.records) == learner.ga_events
    assert sum(r["covers"] for r in log.records) == learner.covers

    # the change: once, at trial 3, after trial 2 ended and before trial 3's first step
    assert log.changes == [(3, "move_food", (1, 1), [(1, 1)])]
    ev = log.events
    i = ev.index(("change", 3))
    assert ev[i - 1] == ("trial_end", 2)
    assert ev[i + 1] == ("step", 3)
    assert ev[0] == ("run_start", 0) and ev[-1] == ("run_end", 0)
    assert world.grid[1, 1] == 2 and world.grid[1, 3] == 1
