"""The package's types: mypy passes on it (``[tool.mypy]`` of pyproject.toml), it ships
``py.typed``, the generic bases name the models the classes declare, and the kernel's
:class:`~ncs_des.kernel.agent.Agent` protocol accepts the agents it drives and refuses others."""

import subprocess
import sys
import textwrap
import tomllib
import typing
from pathlib import Path

import pytest

import ncs_des
from ncs_des.kernel.agent import Agent
from ncs_des.kernel.world import World
from ncs_des.plugins import Plugin
from ncs_des.plugins.builtin import BUILTINS
from ncs_des.worlds.registry import world_kinds

ROOT = Path(__file__).resolve().parent.parent


def mypy(*args: str) -> subprocess.CompletedProcess:
    """``python -m mypy ARGS`` in the repository root (its pyproject.toml configures it)."""
    return subprocess.run([sys.executable, "-m", "mypy", *args], cwd=ROOT, capture_output=True, text=True, timeout=600)


def declared_argument(cls: type, generic: type):
    """The type argument ``cls`` gives ``generic`` (``Plugin`` or ``World``) through its bases,
    type variables resolved where a subclass fills them in; the type variable if none does."""
    unresolved = None
    for klass in cls.__mro__:
        for base in getattr(klass, "__orig_bases__", ()):
            origin = typing.get_origin(base)
            if isinstance(origin, type) and issubclass(origin, generic) and origin is not typing.Generic:
                (arg,) = typing.get_args(base)
                if not isinstance(arg, typing.TypeVar):
                    return arg
                unresolved = unresolved or arg
    return unresolved


@pytest.mark.slow
def test_mypy_passes_on_the_package():
    done = mypy()  # a bare `mypy`: [tool.mypy] packages = ["ncs_des"]
    assert done.returncode == 0, done.stdout + done.stderr
    assert done.stdout.startswith("Success: no issues found"), done.stdout


@pytest.mark.slow
def test_the_agent_protocol_takes_the_kernel_s_agents_and_refuses_others(tmp_path):
    snippet = tmp_path / "agents.py"
    snippet.write_text(textwrap.dedent('''
        from ncs_des.kernel.agent import Agent
        from ncs_des.learner import Learner
        from ncs_des.worlds.arena.scripted import ScriptedAgent

        def takes(agent: Agent) -> None: ...

        def fine(learner: Learner, scripted: ScriptedAgent) -> None:
            takes(learner)
            takes(scripted)

        class Forgetful:
            covers = 0
            ga_events = 0
            def decide(self, x, explore=True, trial=0, trial_time=0): ...
            def continue_action(self, ctx, x) -> bool: return False
            def end_trial(self, ctx) -> None: ...
            def trial_fields(self) -> dict: return {}

        takes(Forgetful())  # no learn()
    '''))
    done = mypy(str(snippet))
    errors = [line for line in done.stdout.splitlines() if ": error:" in line]
    assert len(errors) == 1, done.stdout
    assert 'Argument 1 to "takes" has incompatible type "Forgetful"; expected "Agent"' in errors[0]
    assert "agents.py:20:" in errors[0]


@pytest.mark.slow
def test_a_plugin_s_params_are_typed(tmp_path):
    snippet = tmp_path / "params.py"
    snippet.write_text(textwrap.dedent('''
        from ncs_des.plugins.builtin.mutation import SelfAdaptiveMutation
        from ncs_des.plugins.builtin.selection import FitnessRouletteParents

        def rate(plugin: SelfAdaptiveMutation) -> float:
            return plugin.params.rate_max

        def typo(plugin: SelfAdaptiveMutation) -> float:
            return plugin.params.rate_maxx

        def nothing(plugin: FitnessRouletteParents) -> None:
            return plugin.params
    '''))
    done = mypy(str(snippet))
    errors = [line for line in done.stdout.splitlines() if ": error:" in line]
    assert len(errors) == 1, done.stdout
    assert 'params.py:9: error: "MutationParams" has no attribute "rate_maxx"' in errors[0]


def test_py_typed_ships_with_the_package():
    assert (Path(ncs_des.__file__).parent / "py.typed").is_file()
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "py.typed" in project["tool"]["setuptools"]["package-data"]["ncs_des"]
    assert project["tool"]["mypy"]["packages"] == ["ncs_des"]
    assert any(dep.startswith("mypy") for dep in project["project"]["optional-dependencies"]["test"])


@pytest.mark.parametrize("cls", BUILTINS, ids=lambda c: c.name)
def test_each_builtin_plugin_is_generic_in_its_own_params(cls):
    arg = declared_argument(cls, Plugin)
    if isinstance(arg, typing.TypeVar):  # a base that subclasses reuse with a wider model: its bound admits Params
        bound = arg.__bound__
        assert issubclass(type(None) if cls.Params is None else cls.Params, typing.get_args(bound) or bound), arg
    elif cls.Params is None:
        assert arg is type(None), f"{cls.__name__}: Plugin[None] expected, got {arg!r}"
    else:
        assert arg is cls.Params, f"{cls.__name__}: Plugin[{cls.Params.__name__}] expected, got {arg!r}"


def test_each_builtin_world_is_generic_in_its_own_config():
    kinds = [k for found in world_kinds().values() for k in found if k.dist == "ncs-des"]
    assert {k.kind for k in kinds} >= {"grid", "arena", "gymnasium"}
    for kind in kinds:
        assert declared_argument(kind.cls, World) is kind.cls.Config, kind.kind


def test_plugin_without_params_and_with():
    class Bare(Plugin[None]):
        name = "bare"

    from ncs_des.plugins.builtin.mutation import MutationParams, SelfAdaptiveMutation

    assert Bare().params is None
    params = MutationParams()
    assert SelfAdaptiveMutation(params).params is params


def test_agent_is_a_protocol_of_the_trial_loop_s_calls():
    assert getattr(Agent, "_is_protocol", False)
    members = {"covers", "ga_events", "decide", "continue_action", "learn", "end_trial", "trial_fields"}
    assert members <= set(vars(Agent))
