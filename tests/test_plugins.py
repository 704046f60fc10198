"""Plugins: discovery and its checks, selection, parameters, observers, the fast stage path.

Packages here are distributions on ``sys.path`` made by :func:`install` (a
module and its ``.dist-info``), which ``importlib.metadata`` finds as it
finds any installed package; tests/test_third_party.py installs a real
package with pip and drives it through the command line.
"""

from __future__ import annotations

import importlib.metadata
import os
import sys
import textwrap
import time

import numpy as np
import pluggy
import pytest

import ncs_des
from ncs_des import analysis
from ncs_des.config.loading import scenario_from_dict
from ncs_des.errors import ScenarioError
from ncs_des.kernel.outcomes import StepContext
from ncs_des.plugins import hookimpl
from ncs_des.plugins.builtin.selection import RouletteActionSelection
from ncs_des.plugins.calling import Hooks
from ncs_des.plugins.manager import build_manager
from ncs_des.plugins.registry import ChoiceError, Registry, choose_stages, find_plugins, inspect_plugin
from ncs_des.plugins.stages import DEFAULTS, STAGES
from ncs_des.runs.build import build_run, execute
from ncs_des.runs.runner import run_scenario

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


def install(tmp_path, monkeypatch, module, source, dist, entry_points, group="ncs_des.plugins"):
    """A module plus an installed distribution ``dist`` 0.1 declaring ``entry_points``."""
    root = tmp_path / dist
    root.mkdir()
    (root / f"{module}.py").write_text(textwrap.dedent(source), encoding="utf-8")
    info = root / f"{dist}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist.replace('_', '-')}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[{group}]\n" + entry_points)
    sys.modules.pop(module, None)
    monkeypatch.syspath_prepend(str(root))


@pytest.fixture
def always_north(tmp_path, monkeypatch):
    install(
        tmp_path,
        monkeypatch,
        "my_ncs_plugin",
        PLUGIN_SRC,
        "my_ncs_plugin",
        "always_north = my_ncs_plugin:AlwaysNorth\n",
    )
    yield
    sys.modules.pop("my_ncs_plugin", None)


def scenario(learner=None, record=None, params=None):
    """A Woods1 scenario dict with small defaults."""
    return {
        "world": {"kind": "grid", "map": "woods1"},
        "learner": {"population": 20, **(learner or {})},
        "run": {"trials": 3, "exploit_trials": 0, "runs": 1, "max_steps_per_trial": 30},
        "record": dict(record or {}),
        "params": dict(params or {}),
    }


def refused(data) -> str:
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(data, "s.toml")
    return str(info.value)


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
        self.steps.append((ctx.trial, ctx.action, len(ctx.match), len(ctx.action_set), ctx.outcome.terminated))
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


# ================================================================= discovery
def test_entry_point_plugin_is_discovered_with_its_distribution(always_north):
    spec = find_plugins().find("always_north")
    assert (spec.dist, spec.version) == ("my-ncs-plugin", "0.1")
    assert spec.obj.__name__ == "AlwaysNorth"  # the class: each run makes its own instance
    assert spec.stages == ("select_action",) and spec.problem is None
    assert spec.hooks == {"ncs_select_action"}
    with pytest.raises(LookupError):
        find_plugins(installed=False).find("always_north")


def test_the_entry_point_scan_is_read_once_and_again_when_a_folder_on_the_path_changes(tmp_path, monkeypatch):
    """The installed distributions are read once (each read opens every one's metadata), and again
    when a distribution appears in a folder already on ``sys.path`` (its modification time moves)."""
    from ncs_des import entrypoints

    reads = []
    real = importlib.metadata.entry_points

    def counting(**kwargs):
        reads.append(kwargs["group"])
        return real(**kwargs)

    monkeypatch.setattr(importlib.metadata, "entry_points", counting)
    monkeypatch.setattr(entrypoints, "_SCAN", counting)
    monkeypatch.setattr(entrypoints, "_scans", {})
    site = tmp_path / "site"
    site.mkdir()
    past = time.time_ns() - 60 * 10**9
    os.utime(site, ns=(past, past))
    settled = time.time_ns() - 5 * 10**9  # the path's folders that changed in the last seconds are read each time
    path = [str(site)] + [p for p in sys.path
                          if not os.path.exists(p or ".") or os.stat(p or ".").st_mtime_ns < settled]  # fmt: skip
    monkeypatch.setattr(sys, "path", path)

    def names():
        return {ep.name for ep in entrypoints.entry_points("ncs_des.plugins")}

    assert "late_arrival" not in names() and reads == ["ncs_des.plugins"]
    assert "late_arrival" not in names() and reads == ["ncs_des.plugins"]  # not read again
    (site / "late_plugin.py").write_text(textwrap.dedent(PLUGIN_SRC), encoding="utf-8")
    info = site / "late_plugin-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: late-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[ncs_des.plugins]\nlate_arrival = late_plugin:AlwaysNorth\n")
    os.utime(site, ns=(past + 10**9, past + 10**9))  # a second later than before, and long ago: the key alone
    monkeypatch.setattr(sys, "dont_write_bytecode", True)  # (a __pycache__ in site would change it again)
    try:
        assert "late_arrival" in names() and reads == ["ncs_des.plugins"] * 2
        assert "late_arrival" in names() and reads == ["ncs_des.plugins"] * 2
    finally:
        sys.modules.pop("late_plugin", None)


def test_every_builtin_passes_its_own_checks():
    specs = find_plugins(installed=False).specs
    assert all(s.problem is None for s in specs), [(s.name, s.problem) for s in specs if s.problem]
    for stage in STAGES:  # each stage's default is a built-in that serves it
        assert stage.name in find_plugins(installed=False).find(stage.default).stages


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


class CountingRoulette(RouletteActionSelection):
    """Roulette that counts its calls on the instance: per-run state."""

    name = "counting_roulette"
    made = []

    def __init__(self, params=None):
        super().__init__(params)
        self.calls = 0
        CountingRoulette.made.append(self)

    @hookimpl
    def ncs_select_action(self, learner, ctx):
        self.calls += 1
        return super().ncs_select_action(learner, ctx)


def test_each_run_gets_its_own_plugin_instances(tmp_path, monkeypatch):
    source = "from test_plugins import CountingRoulette\n"
    install(
        tmp_path,
        monkeypatch,
        "counting_mod",
        source,
        "counting_pkg",
        "counting_roulette = counting_mod:CountingRoulette\n",
    )
    CountingRoulette.made.clear()
    loaded = make_loaded(learner={"plugins": {"select_action": "counting_roulette"}}, run={"trials": 2})
    _, first, _ = execute(loaded, 0)
    _, second, _ = execute(loaded, 0)
    a, b = CountingRoulette.made
    assert a is first.pm.get_plugin("counting_roulette") and b is second.pm.get_plugin("counting_roulette")
    assert a.calls == first.step_count and b.calls == second.step_count  # neither saw the other run
    assert first.pm.get_plugin("zcs_bucket_brigade") is not second.pm.get_plugin("zcs_bucket_brigade")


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
        assert find_plugins().find("north_mod").stages == ("select_action",)
        loaded = make_loaded(
            learner={"plugins": {"select_action": "north_mod"}}, run={"trials": 1, "max_steps_per_trial": 5}
        )
        log = StepLog()
        execute(loaded, 0, [log])
        assert [s[1] for s in log.steps] == [0] * 5
    finally:
        sys.modules.pop("ncs_north_mod", None)


def test_broken_entry_point_is_listed_and_refused_when_chosen(tmp_path, monkeypatch):
    install(tmp_path, monkeypatch, "broken_ncs_plugin", "raise ImportError('boom')\n", "broken_ncs_plugin",
            "broken = broken_ncs_plugin:Nothing\n")  # fmt: skip
    try:
        spec = find_plugins().find("broken")  # discovery does not raise
        assert spec.problem == "failed to import broken_ncs_plugin:Nothing: ImportError: boom"
        msg = refused(scenario(learner={"plugins": {"cover": "broken"}}))
        assert msg == (
            "s.toml: learner.plugins.cover: plugin 'broken' (package broken-ncs-plugin): "
            "failed to import broken_ncs_plugin:Nothing: ImportError: boom"
        )
        build_run(make_loaded(), 0)  # unchosen, it does not stop a run
    finally:
        sys.modules.pop("broken_ncs_plugin", None)


# =========================================== problems found without an instance
class WrongArgument:
    name = "wrong_argument"

    @hookimpl
    def ncs_select_action(self, learner, context):
        return 0


class Misspelt:
    name = "misspelt"

    @hookimpl
    def ncs_select_actoin(self, learner, ctx):
        return 0


class NotAGenerator:
    name = "not_a_generator"

    @hookimpl(wrapper=True)
    def ncs_trial_end(self, learner, record):
        return None


class BadParams:
    name = "bad_params"
    Params = dict

    @hookimpl
    def ncs_select_action(self, learner, ctx):
        return 0


class NoHooks:
    name = "no_hooks"

    def ncs_select_action(self, learner, ctx):  # not marked with @hookimpl
        return 0


@pytest.mark.parametrize(
    "obj, problem",
    [
        (WrongArgument, "ncs_select_action(learner, context): argument 'context' not in the hook's specification "
                        "ncs_select_action(learner, ctx)"),
        (Misspelt, "'ncs_select_actoin' is not an ncs-des hook (did you mean 'ncs_select_action'?)"),
        (BadParams, "its Params is <class 'dict'>, not a pydantic model"),
        (NoHooks, "implements no ncs-des hook (hooks are named ncs_change, ncs_checkpoint, ncs_construct, ...)"),
        (WrongArgument(), "the entry point gives a WrongArgument object, not a class or a module: point it at the "
                          "class, so that each run gets its own instance"),
    ],
)  # fmt: skip
def test_inspect_finds_the_problem(obj, problem):
    assert inspect_plugin("p", "pkg", "1", obj).problem == problem


def test_pluggy_checks_what_is_left():
    problem = inspect_plugin("p", "pkg", "1", NotAGenerator).problem
    assert "ncs_trial_end" in problem and "not a generator function" in problem


def registry_with(*classes) -> Registry:
    return Registry(
        find_plugins(installed=False).specs + tuple(inspect_plugin(c.name, "tests", "0", c) for c in classes)
    )


def test_a_plugin_with_a_problem_is_refused_at_its_key():
    with pytest.raises(ChoiceError) as info:
        choose_stages({**DEFAULTS, "select_action": "wrong_argument"}, registry_with(WrongArgument))
    assert info.value.key == "select_action"
    assert str(info.value).startswith("plugin 'wrong_argument' (package tests): ncs_select_action(learner, context)")


# ================================================================= selection
def test_unknown_plugin_names_key_and_lists_available():
    msg = refused(scenario(learner={"plugins": {"select_action": "nope"}}))
    assert (
        msg
        == "s.toml: learner.plugins.select_action: unknown plugin 'nope' for this stage; "
        "available: roulette, roulette_controls, xcs_prediction_array"
    )


def test_unknown_plugin_lists_installed_ones_too(always_north):
    msg = refused(scenario(learner={"plugins": {"select_action": "nope"}}))
    assert msg.endswith("available: always_north, roulette, roulette_controls, xcs_prediction_array")


def test_plugin_of_another_stage_is_refused():
    msg = refused(scenario(learner={"plugins": {"cover": "roulette"}}))
    assert msg == (
        "s.toml: learner.plugins.cover: plugin 'roulette' (package ncs-des): does not serve stage 'cover' "
        "(it lacks ncs_cover); plugins for this stage: centred_random, random_matching"
    )


class TwoStage:
    name = "two_stage"

    @hookimpl
    def ncs_select_action(self, learner, ctx):
        return 0

    @hookimpl
    def ncs_select_parents(self, learner, n):
        return np.zeros(n, dtype=np.int64)


def test_plugin_with_two_stages_chosen_for_one_is_refused():
    registry = registry_with(TwoStage)
    assert registry.find("two_stage").stages == ("select_action", "select_parents")
    with pytest.raises(ChoiceError) as info:
        choose_stages({**DEFAULTS, "select_action": "two_stage"}, registry)
    assert info.value.key == "select_action"
    assert "also implements stage 'select_parents', which is served by 'fitness_roulette'" in str(info.value)


def test_plugin_with_two_stages_chosen_for_both_is_registered_once():
    chosen = choose_stages(
        {**DEFAULTS, "select_action": "two_stage", "select_parents": "two_stage"}, registry_with(TwoStage)
    )
    assert chosen["select_action"] is chosen["select_parents"]


def test_a_package_name_shadowing_a_builtin_is_refused_until_qualified(tmp_path, monkeypatch):
    source = PLUGIN_SRC.replace('name = "always_north"', 'name = "roulette"')
    install(tmp_path, monkeypatch, "shadow_mod", source, "shadow_pkg", "roulette = shadow_mod:AlwaysNorth\n")
    try:
        msg = refused(
            scenario(learner={"plugins": {"select_action": "roulette"}})
        )  # named: ambiguous (unnamed: the built-in)
        version = ncs_des.__version__
        assert msg == (
            "s.toml: learner.plugins.select_action: plugin name 'roulette' is ambiguous: "
            f"ncs-des {version} and shadow-pkg 0.1 both provide it; select 'ncs-des:roulette' or 'shadow-pkg:roulette'"
        )
        assert find_plugins().collisions().keys() == {"roulette"}
        mine = make_loaded(
            learner={"plugins": {"select_action": "shadow-pkg:roulette"}}, run={"trials": 1, "max_steps_per_trial": 4}
        )
        log = StepLog()
        execute(mine, 0, [log])
        assert [s[1] for s in log.steps] == [0] * 4  # the package's plugin served
        builtin = make_loaded(learner={"plugins": {"select_action": "ncs-des:roulette"}})
        _, _, learner = build_run(builtin, 0)
        assert isinstance(learner.pm.get_plugin("roulette"), RouletteActionSelection)
    finally:
        sys.modules.pop("shadow_mod", None)


# ================================================================ parameters
def test_a_plugin_receives_its_validated_params(build):
    _, _, learner = build(learner={"plugins": {"representation": "rbf"}}, params={"rbf": {"spread_min": 0.2}})
    params = learner.pm.get_plugin("rbf").params
    assert params.spread_min == 0.2 and params.centre_init == (0.0, 1.0)  # the rest are the defaults


def test_resolved_scenario_holds_every_selected_plugins_params():
    cfg = scenario_from_dict(
        scenario(learner={"plugins": {"constructivism": "self_adaptive_constructivism"}}), "s.toml"
    )
    assert sorted(cfg.params) == [
        "extra_node",
        "mlp",
        "random_matching",
        "self_adaptive",
        "self_adaptive_constructivism",
    ]
    assert cfg.model_dump(mode="json")["params"]["self_adaptive"] == {"rate_max": 1.0, "step": 1.0}


@pytest.mark.parametrize(
    "params, expected",
    [
        ({"mlp": {"weight_init": [1, -1]}},
         "params.mlp.weight_init: range [low, high] needs low <= high (got [1, -1])"),
        ({"mlp": {"bais": False}}, "params.mlp.bais: unknown key (did you mean 'bias'?)"),
        ({"self_adaptive": {"step": 0}}, "params.self_adaptive.step: Input should be greater than 0 (got 0)"),
        ({"rbf": {"spread_min": 1}},
         "params.rbf: no selected plugin is named 'rbf' (selected: extra_node, fitness_roulette, "
                                     "inverse_fitness_roulette, mlp, none, random_matching, roulette, self_adaptive, "
                                     "tncs, zcs_bucket_brigade, zcs_ga)"),
        ({"roulette": {"x": 1}}, "params.roulette: plugin 'roulette' (package ncs-des) takes no parameters"),
        ({"mlp": 3}, "params.mlp: expected a table of mlp's parameters, got 3"),
    ],
)  # fmt: skip
def test_params_errors_name_the_full_key(params, expected):
    assert refused(scenario(params=params)) == f"s.toml: {expected}"


@pytest.mark.parametrize(
    "key, where",
    [
        ("bias", "params.mlp.bias (or params.rbf.bias)"),
        ("rbf_spread_init", "params.rbf.spread_init"),
        ("match_threshold", "params.extra_node.threshold (or params.any_positive.threshold)"),
        ("ga_per_trial", "params.tncs_trial_end_ga.per_trial"),
    ],
)
def test_a_moved_learner_key_says_where_it_went(key, where):
    assert refused(scenario(learner={key: 1})) == f"s.toml: learner.{key}: moved to {where} (see docs/parameters.md)"


# ================================================================= observers
OBSERVER_SRC = textwrap.dedent(
    """
    from pydantic import BaseModel
    from ncs_des.plugins import Plugin, hookimpl

    SEEN = []


    class Tally(Plugin):
        name = "tally"

        class Params(BaseModel):
            label: str = "x"

        @hookimpl
        def ncs_trial_end(self, learner, record):
            SEEN.append((self.params.label, record["trial"], record["steps"]))


    class Vandal:
        name = "vandal"

        @hookimpl
        def ncs_trial_end(self, learner, record):
            try:
                record["steps"] = -1
            except TypeError:
                SEEN.append("mapping refused")
            try:
                record["hidden_counts"][0] = -1
            except ValueError:
                SEEN.append("array refused")


    class Meddler:
        name = "meddler"

        @hookimpl
        def ncs_select_action(self, learner, ctx):
            return 0

        @hookimpl
        def ncs_trial_end(self, learner, record):
            pass
    """
)


@pytest.fixture
def observers(tmp_path, monkeypatch):
    install(tmp_path, monkeypatch, "tally_mod", OBSERVER_SRC, "tally_pkg",
            "tally = tally_mod:Tally\nvandal = tally_mod:Vandal\nmeddler = tally_mod:Meddler\n")  # fmt: skip
    import tally_mod

    yield tally_mod
    sys.modules.pop("tally_mod", None)


def test_record_observers_run_beside_the_recorder_with_their_params(observers, tmp_path):
    loaded = make_loaded(run={"trials": 3}, record={"observers": ["tally"]}, params={"tally": {"label": "run"}})
    path = run_scenario(loaded, tmp_path / "o.h5")
    steps = analysis.trials(path, "steps")[0].astype(int).tolist()
    assert [("run", t, s) for t, s in enumerate(steps)] == observers.SEEN
    used = analysis.plugins_used(path)
    assert used["observers"] == [{"plugin": "tally", "package": "tally-pkg", "version": "0.1"}]
    assert used["stages"]["select_action"] == {
        "plugin": "roulette",
        "package": "ncs-des",
        "version": ncs_des.__version__,
    }


def test_no_observer_can_change_the_record(observers):
    log = StepLog()
    loaded = make_loaded(run={"trials": 2}, record={"observers": ["vandal"]})
    execute(loaded, 0, [log])
    assert observers.SEEN == ["mapping refused", "array refused"] * 2
    assert all(r["steps"] > 0 for r in log.records)


def test_observer_choices_are_checked(observers):
    msg = refused(scenario(record={"observers": ["meddler"]}))
    assert msg == (
        "s.toml: record.observers.0: plugin 'meddler' (package tally-pkg): implements stage hook(s) "
        "ncs_select_action; select it in learner.plugins, not as an observer"
    )
    assert refused(scenario(record={"observers": ["tally", "nope"]})) == (
        "s.toml: record.observers.1: unknown observer plugin 'nope'; available: tally, tensorboard, vandal"
    )
    assert "does not serve" not in refused(scenario(record={"observers": ["roulette"]}))
    assert refused(scenario(record={"observers": ["tally", "tally"]})).endswith("is listed twice")


# ========================================================== fast stage path
def test_stage_caller_single_implementation_is_the_function(build):
    _, pm, learner = build()
    plugin = pm.get_plugin("roulette")
    assert isinstance(plugin, RouletteActionSelection)
    fn = Hooks(pm).stage("ncs_select_action")
    assert fn == plugin.ncs_select_action
    assert not isinstance(fn, pluggy.HookCaller)


class CtxOnly:
    """Implements ncs_select_action with a subset of the spec's arguments."""

    name = "ctx_only"

    @hookimpl
    def ncs_select_action(self, ctx):
        return 7 if ctx.explore else 6


def test_stage_caller_passes_only_the_arguments_an_impl_takes():
    call = Hooks(build_manager(None, [CtxOnly()])).stage("ncs_select_action")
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
    assert isinstance(Hooks(learner.pm).stage("ncs_select_action"), pluggy.HookCaller)
    fast = Hooks(learner.pm).stage("ncs_reinforce")
    assert fast == learner.pm.get_plugin("zcs_bucket_brigade").ncs_reinforce  # others stay fast
    assert counter.calls == learner.step_count == len(log.steps) > 4
    # the wrapped path chooses exactly what the fast path chooses (same seed)
    plain = StepLog()
    execute(loaded, 0, [plain])
    assert [s[1] for s in plain.steps] == [s[1] for s in log.steps]


def test_wrapper_alone_keeps_the_pluggy_path():
    pm = build_manager(None, [NewStyleCounter()])
    assert Hooks(pm).stage("ncs_select_action") is pm.hook.ncs_select_action


# ============================================================ trial records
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
        assert set(r) >= RECORD_KEYS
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


def test_the_stage_table_of_the_docs_is_the_codes():
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "plugins.md").read_text(encoding="utf-8")
    rows = re.findall(r"^\| `(\w+)` \| ((?:`\w+`(?:, )?)+) \| `(\w+)` \|", text, re.M)
    documented = [(name, tuple(h.strip("`") for h in hooks.split(", ")), default) for name, hooks, default in rows]
    assert documented == [(s.name, s.hooks, s.default) for s in STAGES]
