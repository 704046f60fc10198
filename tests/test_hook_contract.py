"""The hook contract: each hook's category written once, on its hookspec; one
caller (:class:`ncs_des.plugins.calling.Hooks`) for every category, fast for a
plain stage, through pluggy with a wrapper; pluggy's own registration check,
in one line naming the plugin, its package and the hook."""

from __future__ import annotations

import inspect
import re
import sys
import textwrap
import warnings

import numpy as np
import pluggy
import pytest

from ncs_des.cli import main
from ncs_des.errors import ContractBroken
from ncs_des.plugins import checked, hookimpl, hookspecs, signatures, stages
from ncs_des.plugins.calling import ATTRIBUTE, Hooks, Stages
from ncs_des.plugins.manager import build_manager
from ncs_des.plugins.registry import ALL_HOOKS, inspect_plugin
from ncs_des.runs import checkpoint
from ncs_des.runs.build import execute

from conftest import make_loaded


def spec_functions() -> dict:
    """``{name: function}`` of every hookspec pluggy finds in the module."""
    pm = pluggy.PluginManager(hookspecs.PROJECT)
    pm.add_hookspecs(hookspecs)
    return {name: getattr(hookspecs, name) for name in vars(pm.hook) if not name.startswith("_")}


# ============================================================== categories
def test_each_hook_is_in_exactly_one_category():
    found = spec_functions()
    assert set(found) == set(hookspecs.CATEGORY) == set(ALL_HOOKS)
    lists = {c: set(hookspecs.hooks_of(c)) for c in hookspecs.CATEGORIES}
    for name in found:
        assert [c for c, hooks in lists.items() if name in hooks] == [hookspecs.CATEGORY[name]], name
    assert "ncs_rule_traits" in lists[hookspecs.TRAITS]
    assert lists[hookspecs.STATE] == {"ncs_checkpoint", "ncs_restore"}


def test_firstresult_follows_the_category():
    pm = build_manager()
    for name, category in hookspecs.CATEGORY.items():
        assert getattr(pm.hook, name).spec.opts["firstresult"] is (category == hookspecs.STAGE), name


def test_the_stage_lists_are_derived_from_the_hookspecs():
    stage_hooks = hookspecs.hooks_of(hookspecs.STAGE)
    assert set(hookspecs.STAGE_OF) == set(stage_hooks)
    # every stage hook in exactly one stage, every stage with a hook, in the order of the hookspecs
    assert sorted(h for s in stages.STAGES for h in s.hooks) == sorted(stage_hooks)
    for stage in stages.STAGES:
        assert stage.hooks and all(hookspecs.STAGE_OF[h] == stage.name for h in stage.hooks)
    assert set(hookspecs.STAGE_OF.values()) == set(stages.STAGE_NAMES)
    assert frozenset(stage_hooks) == stages.STAGE_HOOKS
    assert hookspecs.hooks_of(hookspecs.OBSERVER) == stages.OBSERVER_HOOKS
    assert not hasattr(stages, "STATE_HOOKS")  # it was used nowhere


def test_the_learner_holds_one_typed_call_per_stage_hook(build):
    _, pm, learner = build()
    assert isinstance(learner.stages, Stages)
    declared = set(vars(Stages).get("__annotations__", {}))
    assert declared == set(ATTRIBUTE.values()) and set(ATTRIBUTE) == set(hookspecs.hooks_of(hookspecs.STAGE))
    assert learner.stages.checked == frozenset()  # the built-ins: called as they are, no check around them
    for hook, attribute in ATTRIBUTE.items():
        assert getattr(learner.stages, attribute) == Hooks(pm).stage(hook), hook
        assert not hasattr(learner, "_" + hook.removeprefix("ncs_"))  # no second way, set on the learner


@pytest.mark.parametrize("hook", sorted(signatures.SIGNATURE))
def test_each_stage_call_is_typed_as_its_hookspec(hook):
    """The Protocol mypy checks a stage call against is the hookspec: the same
    arguments, keyword only, of the same types, and the same return type."""
    spec = inspect.signature(getattr(hookspecs, hook))
    call = inspect.signature(signatures.SIGNATURE[hook].__call__)
    arguments = [p for p in call.parameters.values() if p.name != "self"]
    assert [p.name for p in arguments] == list(spec.parameters)
    assert all(p.kind is inspect.Parameter.KEYWORD_ONLY for p in arguments)
    assert [p.annotation for p in arguments] == [p.annotation for p in spec.parameters.values()]
    assert call.return_annotation == spec.return_annotation
    assert set(signatures.SIGNATURE) == set(hookspecs.hooks_of(hookspecs.STAGE))


class ThirdPartyChooser:
    """A plugin of no built-in, serving select_action: its answers are checked."""

    name = "chooser"
    answer = 0

    @hookimpl
    def ncs_select_action(self, learner, ctx):
        return self.answer


def with_chooser(answer):
    """The default selection, with select_action served by a :class:`ThirdPartyChooser` (package tests)."""
    from dataclasses import replace

    from ncs_des.plugins.registry import Chosen, select

    chooser = type("Chooser", (ThirdPartyChooser,), {"answer": answer})
    selection = select(make_loaded().config)
    spec = inspect_plugin("chooser", "tests", "0", chooser)
    return replace(selection, stages={**selection.stages, "select_action": Chosen(spec)})


def test_a_third_party_stage_gets_the_checked_call_and_a_built_in_does_not():
    from ncs_des.plugins.registry import select

    pm = build_manager(select(make_loaded().config))
    built_in = Stages(pm)
    assert built_in.checked == frozenset()
    assert built_in.select_action is Hooks(pm).stage("ncs_select_action")  # the built-in's own function
    third = build_manager(with_chooser(0))
    stages_ = Stages(third)
    assert stages_.checked == {"ncs_select_action"}
    assert stages_.select_action is not Hooks(third).stage("ncs_select_action")  # the checked call around it
    assert stages_.reinforce is Hooks(third).stage("ncs_reinforce")  # the other stages: built-ins, as they are
    learner = type("Seen", (), {"n_actions": 8})()
    assert stages_.select_action(learner=learner, ctx=None) == 0
    wild = Stages(build_manager(with_chooser(8)))
    with pytest.raises(ContractBroken) as info:
        wild.select_action(learner=learner, ctx=None)
    assert str(info.value) == ("plugin 'chooser' (package tests), hook ncs_select_action: returned a bad value: "
                               "expected an action, an integer 0 .. 7, got 8")


def test_a_manager_that_does_not_say_which_plugins_are_built_in_gets_checked_stages(build):
    _, pm, _ = build()
    raw = pluggy.PluginManager(hookspecs.PROJECT)
    raw.add_hookspecs(hookspecs)
    for name, plugin in pm.list_name_plugin():
        raw.register(plugin, name=name)
    assert Stages(raw).checked == set(checked.CHECKS)  # the stages with a check; the others have none


def test_the_former_shortcuts_call_the_stages(build):
    """``learner.select_parents``, ``mutate`` and ``construct`` (docs/plugins.md before ``learner.stages``)
    still work, for plugins written against them: each is the stage's call."""
    _, _, learner = build(learner={"population": 30})
    calls = []
    stages_ = learner.stages
    stages_.select_parents = lambda learner, n: calls.append(("parents", n)) or np.arange(n)
    stages_.mutate = lambda learner, batch: calls.append(("mutate", len(batch)))
    stages_.construct = lambda learner, batch: calls.append(("construct", len(batch)))
    parents = learner.select_parents(2)
    batch = learner.pop.take(parents)
    learner.mutate(batch)
    learner.construct(batch)
    assert calls == [("parents", 2), ("mutate", 2), ("construct", 2)]


@pytest.mark.parametrize("name", sorted(hookspecs.CATEGORY))
def test_each_hookspec_is_typed_and_documented(name):
    """As pytest's hookspec.py: every argument typed and given a ``:param:``
    line, the return typed and said (and whether it is used)."""
    function = getattr(hookspecs, name)
    signature = inspect.signature(function)
    doc = inspect.getdoc(function) or ""
    assert signature.return_annotation is not inspect.Signature.empty
    for arg in signature.parameters.values():
        assert arg.annotation is not inspect.Parameter.empty, arg.name
        assert re.search(rf"^:param {arg.name}: \S", doc, re.M), arg.name
    params = re.findall(r"^:param (\w+):", doc, re.M)
    assert params == list(signature.parameters), "a :param: line per argument, in order, and no other"
    returned = re.search(r"^:return: (.*)", doc, re.M | re.S)
    assert returned and re.search(r"\b(Used|ignored)\b", returned.group(1)), "the return, and whether it is used"


# ============================================================ one caller
class Plain:
    name = "plain"

    def __init__(self):
        self.seen = []

    @hookimpl
    def ncs_trial_end(self, learner, record):
        self.seen.append(("trial_end", record["trial"]))

    @hookimpl
    def ncs_checkpoint(self, learner):
        return {"n": len(self.seen)}

    @hookimpl
    def ncs_restore(self, learner, state):
        self.seen.append(("restore", state))

    @hookimpl
    def ncs_rule_traits(self):
        return {"mine": 1.5}


class Silent:
    name = "silent"

    @hookimpl
    def ncs_checkpoint(self):
        return None


class Wrapping:
    """New-style wrappers on an observer, a state hook and the traits hook."""

    name = "wrapping"

    def __init__(self):
        self.calls = []

    @hookimpl(wrapper=True)
    def ncs_trial_end(self, learner, record):
        self.calls.append("trial_end")
        return (yield)

    @hookimpl(wrapper=True)
    def ncs_checkpoint(self, learner):
        answers = yield
        self.calls.append(("checkpoint", list(answers)))
        return answers

    @hookimpl(wrapper=True)
    def ncs_restore(self, learner, state):
        self.calls.append("restore")
        return (yield)

    @hookimpl(wrapper=True)
    def ncs_rule_traits(self, params):
        self.calls.append("traits")
        return (yield)


class OldWrapping:
    name = "old_wrapping"

    def __init__(self):
        self.calls = 0

    @hookimpl(hookwrapper=True)
    def ncs_checkpoint(self, learner):
        self.calls += 1
        yield


def test_each_category_has_its_own_way_of_calling(build):
    _, pm, _ = build()
    hooks = Hooks(pm)
    with pytest.raises(ValueError, match="ncs_step is of category 'observer'; this way calls 'stage' hooks"):
        hooks.stage("ncs_step")
    with pytest.raises(ValueError, match="ncs_select_action is of category 'stage'"):
        hooks.observer("ncs_select_action")
    with pytest.raises(ValueError, match="calls 'state' or 'traits' or 'validation' hooks"):
        hooks.each("ncs_trial_end")
    with pytest.raises(ValueError, match="ncs_nope is not an ncs-des hook"):
        hooks.stage("ncs_nope")


def test_a_plain_stage_is_its_function_and_plain_observers_are_called_directly():
    plain = Plain()
    pm = build_manager(None, [plain])
    hooks = Hooks(pm)
    assert hooks.observer("ncs_step") is None  # nobody observes it: the caller skips the call
    call = hooks.observer("ncs_trial_end")
    assert not isinstance(call, pluggy.HookCaller)
    assert call(learner=None, record={"trial": 4}) == [None]
    hooks.notify("ncs_trial_end", learner=None, record={"trial": 5})
    hooks.notify("ncs_run_start", learner=None, world=None, run_index=0)  # nobody: nothing happens
    assert plain.seen == [("trial_end", 4), ("trial_end", 5)]


def test_each_plugin_answers_apart_in_registration_order_through_pluggy():
    pm = build_manager(None, [Plain(), Silent()])
    seen = []
    pm.add_hookcall_monitoring(lambda name, impls, kwargs: seen.append((name, [i.plugin_name for i in impls])),
                               lambda outcome, name, impls, kwargs: None)  # fmt: skip
    calls = Hooks(pm).each("ncs_checkpoint")
    assert [c.name for c in calls] == ["plain", "silent"]
    assert [c(learner=None) for c in calls] == [{"n": 0}, None]
    # pluggy's monitoring sees each call, with that plugin alone
    assert seen == [("ncs_checkpoint", ["plain"]), ("ncs_checkpoint", ["silent"])]


def test_a_wrapper_on_an_observer_keeps_the_pluggy_path_and_runs():
    plain, wrapping = Plain(), Wrapping()
    hooks = Hooks(build_manager(None, [plain, wrapping]))
    call = hooks.observer("ncs_trial_end")
    assert isinstance(call, pluggy.HookCaller)
    call(learner=None, record={"trial": 0})
    assert wrapping.calls == ["trial_end"] and plain.seen == [("trial_end", 0)]


@pytest.mark.parametrize("wrapper_cls", [Wrapping, OldWrapping])
def test_a_wrapped_checkpoint_saves_the_states_not_a_generator(wrapper_cls):
    plain, wrapper = Plain(), wrapper_cls()
    pm = build_manager(None, [plain, Silent(), wrapper])
    text, arrays = checkpoint.plugin_states(pm, None)
    from ncs_des.runs import statedata

    assert statedata.loads(text) == {"plain": {"n": 0}}  # the wrapper saves nothing of its own
    if wrapper_cls is Wrapping:
        assert wrapper.calls == [("checkpoint", [{"n": 0}]), ("checkpoint", [])]  # each plugin's call, wrapped
    else:
        assert wrapper.calls == 2


def test_a_wrapped_restore_and_traits_hook_reach_the_plugins(build, tmp_path):
    plain, wrapping = Plain(), Wrapping()
    _, pm, learner = build(observers=[plain, wrapping])
    assert wrapping.calls == ["traits"]  # the learner asked each plugin's traits through pluggy, wrapped
    assert learner.pop.declared == {"mine": 1.5}
    saved = checkpoint.Saved(path=tmp_path / "c.npz", next_trial=0, now=0, done=0, steps=0, wall_seconds=0.0,
                             learner_arrays={}, learner_values={}, world={}, plugins={"plain": {"n": 3}})  # fmt: skip
    checkpoint.restore_plugins(pm, learner, saved)
    assert plain.seen == [("restore", {"n": 3})] and wrapping.calls == ["traits", "restore"]


def test_a_wrapped_stage_gives_the_same_run_as_the_fast_path():
    class Timer:
        name = "timer"

        def __init__(self):
            self.calls = 0

        @hookimpl(wrapper=True)
        def ncs_reinforce(self, learner, ctx):
            self.calls += 1
            return (yield)

    loaded = make_loaded(learner={"population": 30}, run={"trials": 3, "max_steps_per_trial": 30})
    timer = Timer()
    _, wrapped, _ = execute(loaded, 0, [timer])
    _, plain, _ = execute(loaded, 0)
    assert isinstance(Hooks(wrapped.pm).stage("ncs_reinforce"), pluggy.HookCaller)
    assert not isinstance(Hooks(plain.pm).stage("ncs_reinforce"), pluggy.HookCaller)
    assert timer.calls == wrapped.step_count > 0
    assert np.array_equal(wrapped.pop.fitness, plain.pop.fitness)


def test_the_former_callers_are_gone_and_serving_stays(build):
    from ncs_des.plugins import manager

    _, pm, _ = build()
    for former in ("stage_caller", "stage_callers", "observer_caller"):
        assert not hasattr(manager, former)  # replaced by Stages(pm) and Hooks(pm).observer
    assert not hasattr(Hooks, "stages")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert manager.serving(pm, "ncs_select_action").startswith("plugin 'roulette' (package ")


# ======================================================== the one check
class BadArgument:
    name = "bad_argument"

    @hookimpl
    def ncs_trial_end(self, learner, record, extra, more):
        pass


class NotAGenerator:
    name = "not_a_generator"

    @hookimpl(hookwrapper=True)
    def ncs_step(self, learner, ctx):
        return None


def test_pluggy_refuses_a_bad_signature_in_one_line_naming_the_hook():
    problem = inspect_plugin("p", "pkg", "1", BadArgument).problem
    assert problem == ("ncs_trial_end(learner, record, extra, more): arguments 'extra', 'more' not in the hook's "
                       "specification ncs_trial_end(learner, record)")  # fmt: skip
    problem = inspect_plugin("p", "pkg", "1", NotAGenerator).problem
    assert "\n" not in problem and problem.startswith("ncs_step: hookimpl definition: ncs_step(self, learner, ctx)")
    assert "not a generator function" in problem


def test_the_argument_check_is_pluggys_own(monkeypatch):
    """The registry has no argument check of its own: pluggy's refusal is the one reported."""
    told = []
    original = pluggy.PluginManager._verify_hook

    def verify(self, hook, hookimpl):
        told.append(hook.name)
        return original(self, hook, hookimpl)

    monkeypatch.setattr(pluggy.PluginManager, "_verify_hook", verify)
    assert inspect_plugin("p", "pkg", "1", BadArgument).problem.startswith("ncs_trial_end(")
    assert told == ["ncs_trial_end"]


BAD_PLUGIN = """
from ncs_des.plugins import hookimpl


class Chooser:
    name = "chooser"

    @hookimpl
    def ncs_select_action(self, learner, context):
        return 0
"""


def test_a_bad_hook_signature_is_one_clean_line_at_validate(tmp_path, monkeypatch, capsys):
    root = tmp_path / "site"
    root.mkdir()
    (root / "bad_chooser.py").write_text(textwrap.dedent(BAD_PLUGIN), encoding="utf-8")
    info = root / "bad_chooser-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: bad-chooser\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[ncs_des.plugins]\nchooser = bad_chooser:Chooser\n")
    monkeypatch.syspath_prepend(str(root))
    scenario = tmp_path / "s.toml"
    scenario.write_text('[world]\nkind = "grid"\nmap = "woods1"\n\n[learner]\npopulation = 20\n\n'
                        '[learner.plugins]\nselect_action = "chooser"\n', encoding="utf-8")  # fmt: skip
    try:
        status = main(["validate", str(scenario)])
    finally:
        sys.modules.pop("bad_chooser", None)
    err = capsys.readouterr().err
    assert status == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    line = lines[0]
    assert line.startswith("ncs-des: error: ") and "s.toml" in line
    assert "plugin 'chooser' (package bad-chooser)" in line
    assert ("ncs_select_action(learner, context): argument 'context' not in the hook's specification "
            "ncs_select_action(learner, ctx)") in line  # fmt: skip


def test_the_learner_calls_through_its_managers_hooks(build):
    world, pm, learner = build()
    assert learner.hooks.pm is pm and learner.n_outputs == world.n_actions + 1
