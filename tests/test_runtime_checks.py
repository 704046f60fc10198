"""A world's and a plugin's outputs are checked as they run, and blamed on them (issue 25 §3).

Third-party world kinds and plugins are classes defined here, offered to
ncs-des as a package's entry points (``importlib.metadata.entry_points`` is
patched in process), and run through the real kernel by ``ncs_des.cli.main``:
each breach is one line naming the world (kind, class, package) or the plugin
(name, package, hook), the run, the trial and the step, what was expected and
what came; status 1; the partial history kept.
"""

from __future__ import annotations

import importlib.metadata
import math
import re
import time
from types import SimpleNamespace
from typing import Literal

import numpy as np
import pytest

from ncs_des.cli import main
from ncs_des.errors import ContractBroken
from ncs_des.kernel.guard import MOVE_CAUSES, action_problem, observation_problem, outcome_problem, rows_problem
from ncs_des.kernel.outcomes import Cause, Outcome
from ncs_des.kernel.simulation import Plan, simulate
from ncs_des.plugins import hookimpl
from ncs_des.worlds import WorldCheckError, check_world
from ncs_des.worlds.grid import GridWorld
from ncs_des.worlds.grid.config import GridConfig

from conftest import make_loaded

WORLDS_DIST, PLUGINS_DIST = "acme-worlds", "acme-plugins"
#: the world breaks after this many moves: beyond the 100 of validate's check, within the run
AFTER = 150


class AcmeConfig(GridConfig):
    kind: Literal["acme"]


class Acme(GridWorld):
    """A third-party grid world that starts to misbehave after AFTER moves;
    ``broke`` records (trial, steps done in it) when it did."""

    kind = "acme"
    Config = AcmeConfig
    broke = None

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.moves = self.trials = self.in_trial = 0

    def reset(self):
        self.trials += 1
        self.in_trial = 0
        return super().reset()

    def perform(self, env, action):
        self.moves += 1
        event = super().perform(env, action)
        self.in_trial += 1
        return event

    def spoil(self):
        """True once the world has made AFTER moves (and records where)."""
        if self.moves < AFTER:
            return False
        type(self).broke = (self.trials - 1, self.in_trial)
        return True


class NanReward(Acme):
    def perform(self, env, action):
        self.moves += 1
        if self.moves >= AFTER:
            type(self).broke = (self.trials - 1, self.in_trial)
            return env.timeout(1, value=Outcome(math.nan, False, 1, Cause.ACTION_END))
        event = super(Acme, self).perform(env, action)
        self.in_trial += 1
        return event


class ZeroDuration(Acme):
    def perform(self, env, action):
        self.moves += 1
        if self.moves >= AFTER:
            type(self).broke = (self.trials - 1, self.in_trial)
            return env.timeout(0, value=Outcome(0.0, False, 0, Cause.ACTION_END))
        event = super(Acme, self).perform(env, action)
        self.in_trial += 1
        return event


class NanObservation(Acme):
    def observe(self):
        x = super().observe()
        return np.where(np.arange(x.size) == 3, np.nan, x) if self.spoil() else x


class IntObservation(Acme):
    def observe(self):
        x = super().observe()
        return x.astype(np.int64) if self.spoil() else x


class WrongShape(Acme):
    def observe(self):
        x = super().observe()
        return x[:14] if self.spoil() else x


class Wild:
    """A third-party action selection returning ``value``."""

    name = "wild"
    value = -1

    @hookimpl
    def ncs_select_action(self, learner, ctx):
        return self.value


class Strays:
    """A third-party parent selection returning rows past the rule-base."""

    name = "strays"

    @hookimpl
    def ncs_select_parents(self, learner, n):
        return np.arange(n) + learner.pop.size


class ShortDeletion:
    """A third-party deletion returning one row fewer than asked."""

    name = "short"

    @hookimpl
    def ncs_select_deletion(self, learner, n, incoming):
        return np.zeros(n - 1, dtype=np.int64)


def offer(monkeypatch, worlds=None, plugins=None):
    """Offer ``{name: class}`` as entry points of the packages acme-worlds and acme-plugins."""
    real = importlib.metadata.entry_points
    extra = {
        "ncs_des.worlds": [(name, cls, WORLDS_DIST) for name, cls in (worlds or {}).items()],
        "ncs_des.plugins": [(name, cls, PLUGINS_DIST) for name, cls in (plugins or {}).items()],
    }

    def entry_points(**kwargs):
        if "group" not in kwargs:  # every group at once (numba asks so, when it first compiles): as it is
            return real(**kwargs)
        found = list(real(**kwargs))
        for name, cls, dist in extra.get(kwargs.get("group"), []):
            found.append(SimpleNamespace(name=name, value=f"{cls.__module__}:{cls.__qualname__}",
                                         dist=SimpleNamespace(name=dist, version="1.0"),
                                         load=lambda cls=cls: cls))  # fmt: skip
        return found

    monkeypatch.setattr(importlib.metadata, "entry_points", entry_points)


def scenario(folder, world="acme", plugins="", trials=40):
    path = folder / "s.toml"
    path.write_text(f"""\
[world]
kind = "{world}"
map = "woods1"
[learner]
population = 200
[learner.plugins]
{plugins}
[run]
trials = {trials}
exploit_trials = 0
runs = 1
seed = 3
max_steps_per_trial = 100
[record]
checkpoint_every = 1
""", encoding="utf-8")
    return path


def run_cli(folder, capsys, *extra):
    status = main(["run", str(scenario(folder, *extra)), "-o", str(folder / "out.h5"), "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    return status, err


def assert_stopped(folder, status, err, *parts):
    """One line, status 1, naming each of ``parts``; the partial history kept, no history written."""
    assert status == 1, err
    assert len(err) == 1 and err[0].startswith("ncs-des: error: run failed: "), err
    for part in parts:
        assert part in err[0], (part, err[0])
    assert "Traceback" not in err[0]
    partial = folder / "out.h5.partial"
    assert partial.is_dir() and not (folder / "out.h5").exists()
    assert f"what the run wrote is in {partial}" in err[0]
    return err[0]


WORLD_CASES = [
    (NanReward, "perform() answered a bad outcome: expected Outcome.reward a finite number, got nan"),
    (ZeroDuration, "perform() answered a bad outcome: expected Outcome.duration a whole number of ticks >= 1, got 0"),
    (NanObservation,
     "observe() returned a bad observation: expected finite values, got nan at index 3 (1 of 16 not finite)"),
    (IntObservation, "observe() returned a bad observation: expected a float array, got dtype int64"),
    (WrongShape, "observe() returned a bad observation: expected shape (16,) (n_inputs), got shape (14,)"),
]


@pytest.mark.parametrize("cls, what", WORLD_CASES, ids=[c.__name__ for c, _ in WORLD_CASES])
def test_a_world_that_breaks_its_contract_stops_the_run_in_one_line_naming_it(tmp_path, capsys, monkeypatch, cls, what):
    offer(monkeypatch, worlds={"acme": cls})
    cls.broke = None
    status, err = run_cli(tmp_path, capsys)
    assert cls.broke is not None  # it did misbehave, in the run (validate's short check saw it behave)
    trial, step = cls.broke
    line = assert_stopped(tmp_path, status, err,
                          f"run 0: world 'acme' (test_runtime_checks.{cls.__name__}, package acme-worlds)",
                          f" at trial {trial} after {step} steps: ", what)  # fmt: skip
    assert trial >= 1  # the trials before it are in the partial history, checkpointed
    assert line.endswith("--debug shows the traceback")


ACTIONS = [(-1, "got -1"), (8, "got 8"), (0.5, "got 0.5"), (None, "got None"), (True, "got True")]


@pytest.mark.parametrize("value, came", ACTIONS, ids=[repr(v) for v, _ in ACTIONS])
def test_an_action_out_of_range_is_blamed_on_the_plugin_and_its_hook(tmp_path, capsys, monkeypatch, value, came):
    wild = type("Wild", (Wild,), {"value": value})
    offer(monkeypatch, plugins={"wild": wild})
    status, err = run_cli(tmp_path, capsys, "grid", 'select_action = "wild"')
    assert_stopped(tmp_path, status, err,
                   "run 0: plugin 'wild' (package acme-plugins), hook ncs_select_action at trial 0 after 0 steps: ",
                   f"returned a bad value: expected an action, an integer 0 .. 7, {came}")  # fmt: skip


def test_parent_rows_out_of_range_are_blamed_on_the_plugin(tmp_path, capsys, monkeypatch):
    offer(monkeypatch, plugins={"strays": Strays})
    status, err = run_cli(tmp_path, capsys, "grid", 'select_parents = "strays"')
    line = assert_stopped(tmp_path, status, err,
                          "plugin 'strays' (package acme-plugins), hook ncs_select_parents at trial ",
                          "returned a bad value: expected rows 0 .. 199 (the rule-base), got [200 201]")  # fmt: skip
    assert "population.py" not in line


def test_a_deletion_of_the_wrong_size_is_blamed_on_the_plugin(tmp_path, capsys, monkeypatch):
    offer(monkeypatch, plugins={"short": ShortDeletion})
    status, err = run_cli(tmp_path, capsys, "grid", 'delete = "short"')
    line = assert_stopped(
        tmp_path, status, err, "plugin 'short' (package acme-plugins), hook ncs_select_deletion at trial "
    )
    asked, came = map(
        int, re.search(r"returned a bad value: expected (\d+) rows, got (\d+)$", line.split("; ")[0]).groups()
    )
    assert came == asked - 1


# ---------------------------------------------------------------- agreement with check_world
class Broken(GridWorld):
    """A grid world whose every answer is ``spoilt``: the run and check_world see the same breach."""

    spoilt = staticmethod(lambda x: x)
    answer = None

    def reset(self):
        return self.spoilt(super().reset())

    def observe(self):
        return self.spoilt(super().observe())

    def perform(self, env, action):
        if self.answer is None:
            return super().perform(env, action)
        return env.timeout(1, value=self.answer)


BREACHES = {
    "nan input": {"spoilt": staticmethod(lambda x: x * np.nan)},
    "int64 input": {"spoilt": staticmethod(lambda x: x.astype(np.int64))},
    "float32 is a float": {"spoilt": staticmethod(lambda x: x.astype(np.float32))},
    "list input": {"spoilt": staticmethod(lambda x: list(x))},
    "2-D input": {"spoilt": staticmethod(lambda x: x[None, :])},
    "inf reward": {"answer": Outcome(math.inf, False, 1, Cause.ACTION_END)},
    "string reward": {"answer": Outcome("1", False, 1, Cause.ACTION_END)},
    "done without goal": {"answer": Outcome(0.0, True, 1, Cause.ACTION_END)},
    "a kernel cause": {"answer": Outcome(0.0, False, 1, Cause.DROPPED)},
    "float duration": {"answer": Outcome(0.0, False, 1.0, Cause.ACTION_END)},
    "not an outcome": {"answer": (0.0, False, 1, Cause.ACTION_END)},
}


def grid(cls):
    return cls.from_config(GridConfig(kind="grid", map="woods1"), ".", np.random.default_rng(0))


@pytest.mark.parametrize("name", BREACHES)
def test_what_check_world_refuses_the_run_refuses_and_the_reverse(build, name):
    cls = type("Broken", (Broken,), BREACHES[name])
    try:
        check_world(grid(cls), steps=50)
        refused = None
    except WorldCheckError as exc:
        refused = str(exc).split(": ", 2)[-1]  # "check_world: Broken.observe() returned ...: <problem>"
    _, _, learner = build(learner={"population": 50})
    try:
        simulate(grid(cls), learner, Plan(trials=3, max_steps_per_trial=50))
        stopped = None
    except ContractBroken as exc:
        stopped = exc.what.split(": ", 1)[-1]
    if name == "float32 is a float":
        assert refused is None and stopped is None
    else:
        assert refused is not None and stopped is not None
        assert refused.endswith(stopped) or stopped.endswith(refused), (refused, stopped)


def test_the_checks_accept_what_the_built_ins_hand_over():
    assert action_problem(np.int64(3), 8) is None and action_problem(7, 8) is None
    assert action_problem(np.bool_(True), 8) is not None
    assert rows_problem(np.array([0, 199]), 200, 2) is None and rows_problem(np.empty(0), 200) is None
    assert rows_problem([1, 2], 200) is not None and rows_problem(np.array([-1]), 200) is not None
    assert observation_problem(np.zeros(16, dtype=np.float32), 16) is None
    assert outcome_problem(Outcome(np.float64(2.0), np.bool_(True), np.int64(3), Cause.GOAL), MOVE_CAUSES, 3) is None
    assert "at least duration = 3" in outcome_problem(Outcome(0.0, False, 3, Cause.ACTION_END), MOVE_CAUSES, 2)


# ---------------------------------------------------------------- validate
class Noisy(Acme):
    """Broken from its first move: validate sees it."""

    def perform(self, env, action):
        return env.timeout(1, value=Outcome(math.nan, False, 1, Cause.ACTION_END))


def test_validate_gives_a_third_party_world_a_short_seeded_check(tmp_path, capsys, monkeypatch):
    offer(monkeypatch, worlds={"acme": Noisy})
    path = scenario(tmp_path)
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith(f"ncs-des: error: {path}: world: world kind 'acme' (test_runtime_checks.")
    assert "Noisy, package acme-worlds) fails its check: Noisy.perform() answered a bad outcome: " \
           "expected Outcome.reward a finite number, got nan" in err[0]  # fmt: skip
    assert (
        main(["run", str(path), "-o", str(tmp_path / "out.h5"), "--no-progress"]) == 2
    )  # before a run: nothing written
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert not list(tmp_path.glob("out.h5*"))


def test_a_third_party_world_that_keeps_the_contract_validates_in_under_a_second(tmp_path, capsys, monkeypatch):
    offer(monkeypatch, worlds={"acme": Acme})
    path = scenario(tmp_path)
    main(["validate", str(path)])  # once to import what validating needs
    capsys.readouterr()
    t0 = time.perf_counter()
    assert main(["validate", str(path)]) == 0
    assert time.perf_counter() - t0 < 1.0
    assert "ok" in capsys.readouterr().out


def test_a_builtin_world_is_not_rechecked(monkeypatch):
    from ncs_des.worlds import check

    monkeypatch.setattr(check, "check_world", lambda *a, **k: pytest.fail("a built-in kind was checked"))
    loaded = make_loaded()
    check.check_third_party(loaded.config.world, loaded.base_dir)


class Hasty(GridWorld):
    """Its moves last one tick but their events fire at once."""

    def perform(self, env, action):
        return env.timeout(0, value=super().perform(env, action).value)


def test_a_world_whose_events_fire_before_their_durations_is_refused_by_both(build):
    with pytest.raises(
        WorldCheckError, match=r"expected the event to fire at least duration = 1 ticks after the action started, got 0"
    ):
        check_world(grid(Hasty), steps=20)
    _, _, learner = build(learner={"population": 50})
    with pytest.raises(
        ContractBroken,
        match=r"world 'grid' \(test_runtime_checks\.Hasty\) at trial 0 after 0 steps: perform\(\) answered a bad "
        r"outcome: expected the event to fire at least duration = 1 ticks after the action started, got 0",
    ):
        simulate(grid(Hasty), learner, Plan(trials=3, max_steps_per_trial=50))


def test_our_worlds_run_unchecked_and_a_subclass_from_elsewhere_behind_the_checked_world():
    """The grid and the arena are called as they are; a subclass defined outside ncs_des (Hasty, here)
    and the gymnasium world (its answers are another program's) run behind CheckedWorld, which
    passes a kept contract through unchanged: the same input object, the same outcome."""
    import simpy

    from ncs_des.kernel.guard import CheckedWorld, checked_world
    from ncs_des.worlds.arena import ArenaConfig, PhototaxisWorld
    from ncs_des.worlds.gymenv import GymWorld

    plain = grid(GridWorld)
    assert checked_world(plain) is plain
    arena = PhototaxisWorld(ArenaConfig(kind="arena"))
    assert checked_world(arena) is arena
    assert not GymWorld.trusted
    hasty = grid(Hasty)
    wrapped = checked_world(hasty)
    assert isinstance(wrapped, CheckedWorld) and wrapped.world is hasty and wrapped.n_actions == hasty.n_actions
    inner = grid(type("Elsewhere", (GridWorld,), {}))
    checked, twin = checked_world(inner), grid(GridWorld)
    assert isinstance(checked, CheckedWorld)
    assert np.array_equal(checked.reset(), twin.reset())
    env, env_twin = simpy.Environment(), simpy.Environment()
    for action in (0, 3, 5, 1):
        e, t = checked.perform(env, action), twin.perform(env_twin, action)
        env.run(e)
        env_twin.run(t)
        assert env.now == env_twin.now and e.value == t.value
        assert np.array_equal(checked.observe(), twin.observe())
