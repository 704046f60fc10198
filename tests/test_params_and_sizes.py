"""Issue 25 sections 4 and 6: plugin parameters and names (unknown keys with "did you mean",
a default that a package shadows, combination checks at validate through ``ncs_validate``),
and sizes that run away (every count's maximum, overflowing values, gymnasium arguments,
``--dask`` addresses, the arena's speed bound and a property test of its trajectories).

Packages are distributions on ``sys.path`` (a module and its ``.dist-info``), which
``importlib.metadata`` finds as it finds an installed package.
"""

from __future__ import annotations

import sys
import textwrap
import time
from pathlib import Path

import pytest

from ncs_des.cli import main
from ncs_des.config.loading import load, scenario_from_dict
from ncs_des.errors import ScenarioError

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "scenarios"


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


def refused(data) -> str:
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(data, "s.toml")
    return str(info.value)


def woods(learner=None, params=None, run=None):
    return {
        "world": {"kind": "grid", "map": "woods1"},
        "learner": {"population": 20, **(learner or {})},
        "run": {"trials": 3, "exploit_trials": 0, "runs": 1, "max_steps_per_trial": 30, **(run or {})},
        "params": dict(params or {}),
    }


def one_error(capsys, argv, status=2) -> str:
    """``main(argv)`` exits with ``status`` and prints exactly one ``ncs-des: error:`` line (returned)."""
    code = main([str(a) for a in argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == status, err
    assert len(err) == 1 and err[0].startswith("ncs-des: error: "), err
    return err[0]


# =============================================================== section 4: unknown keys
LOOSE = """
    from pydantic import BaseModel, ConfigDict, Field
    from ncs_des.plugins import Plugin, hookimpl

    class Loose(Plugin):
        name = "loose"

        class Params(BaseModel):          # README's own example: a plain BaseModel (extra = "ignore")
            epsilon: float = Field(0.1, ge=0, le=1)

        @hookimpl
        def ncs_select_action(self, learner, ctx):
            return 0

    class Allowing(Plugin):
        name = "allowing"

        class Params(BaseModel):
            model_config = ConfigDict(extra="allow")
            rate: float = Field(0.5, alias="learning_rate")

        @hookimpl
        def ncs_select_action(self, learner, ctx):
            return 0
"""


@pytest.fixture
def loose(tmp_path, monkeypatch):
    install(tmp_path, monkeypatch, "loose_mod", LOOSE, "loose_pkg",
            "loose = loose_mod:Loose\nallowing = loose_mod:Allowing\n")  # fmt: skip
    yield
    sys.modules.pop("loose_mod", None)


def test_a_plain_basemodel_params_refuses_an_unknown_key_with_did_you_mean(loose, tmp_path, capsys):
    scenario = tmp_path / "s.toml"
    scenario.write_text((SCENARIOS / "woods1.toml").read_text() + '\n[params.loose]\nepsilon = 0.2\n')
    sets = ["--set", "learner.plugins.select_action=loose"]
    assert main(["validate", str(scenario), *sets]) == 0  # the known key is taken
    capsys.readouterr()
    line = one_error(capsys, ["validate", scenario, *sets, "--set", "params.loose.epsilonn=0.9"])
    assert line.endswith("params.loose.epsilonn: unknown key (did you mean 'epsilon'?)"), line
    assert load(scenario, sets[1:]).config.params["loose"].epsilon == 0.2


def test_an_unknown_key_is_refused_whatever_extra_the_params_allow(loose):
    choice = {"plugins": {"select_action": "allowing"}}
    assert refused(woods(choice, {"allowing": {"learning_rat": 0.1}})) == (
        "s.toml: params.allowing.learning_rat: unknown key (did you mean 'learning_rate'?)")
    assert refused(woods(choice, {"allowing": {"colour": 1}})) == "s.toml: params.allowing.colour: unknown key"
    cfg = scenario_from_dict(woods(choice, {"allowing": {"learning_rate": 0.1}}), "s.toml")
    assert cfg.params["allowing"].rate == 0.1


@pytest.mark.parametrize(
    ("key", "expected"),
    [
        ("run.trails=3", "run.trails: unknown key (did you mean 'trials'?)"),
        ("learner.betta=0.5", "learner.betta: unknown key (did you mean 'beta'?)"),
        ("world.sped=0.1", "world.sped: unknown key (did you mean 'speed'?)"),
        ("record.snapshot_evry=3", "record.snapshot_evry: unknown key (did you mean 'snapshot_every'?)"),
        ("params.rbf.spread_mn=0.1", "params.rbf.spread_mn: unknown key (did you mean 'spread_min'?)"),
        ("run.colour=3", "run.colour: unknown key"),
    ],
)
def test_a_misspelt_scenario_key_gets_did_you_mean(capsys, key, expected):
    line = one_error(capsys, ["validate", SCENARIOS / "phototaxis.toml", "--set", key])
    assert line.endswith(f": {expected}"), line


# =============================================================== section 4: shadowing
SHADOW = """
    from ncs_des.plugins import Plugin, hookimpl

    class Mine(Plugin):
        name = "roulette"

        @hookimpl
        def ncs_select_action(self, learner, ctx):
            return 0
"""


@pytest.fixture
def shadow(tmp_path, monkeypatch):
    install(tmp_path, monkeypatch, "shadow_mod", SHADOW, "shadow_pkg", "roulette = shadow_mod:Mine\n")
    yield
    sys.modules.pop("shadow_mod", None)


@pytest.mark.parametrize("name", sorted(p.stem for p in SCENARIOS.glob("*.toml") if "gym" not in p.stem))
def test_a_package_shadowing_a_default_leaves_every_shipped_scenario_valid(shadow, capsys, name):
    text = (SCENARIOS / f"{name}.toml").read_text()
    if "select_action" in text:  # names another plugin: nothing to note
        assert 'select_action = "roulette"' not in text
        assert main(["validate", str(SCENARIOS / f"{name}.toml")]) == 0
        assert "ncs-des:" not in capsys.readouterr().err
        return
    assert main(["validate", str(SCENARIOS / f"{name}.toml")]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("ncs-des: note: ") and "shadow-pkg 0.1" in err[0], err
    assert "built-in 'roulette'" in err[0] and "'shadow-pkg:roulette'" in err[0]
    assert load(SCENARIOS / f"{name}.toml").config.learner.plugins.select_action == "ncs-des:roulette"


def test_a_shadowed_name_given_explicitly_still_needs_dist_name(shadow):
    assert "is ambiguous" in refused(woods({"plugins": {"select_action": "roulette"}}))
    mine = scenario_from_dict(woods({"plugins": {"select_action": "shadow-pkg:roulette"}}), "s.toml")
    assert mine.learner.plugins.select_action == "shadow-pkg:roulette"


def test_without_a_shadowing_package_the_resolved_default_is_the_bare_name(capsys):
    assert load(SCENARIOS / "woods1.toml").config.learner.plugins.select_action == "roulette"
    assert main(["validate", str(SCENARIOS / "woods1.toml")]) == 0
    assert capsys.readouterr().err == ""
