"""Issue 25 sections 4 and 6: plugin parameters and names (unknown keys with "did you mean",
a default that a package shadows, combination checks at validate through ``ncs_validate``),
and sizes that run away (every count's maximum, overflowing values, gymnasium arguments,
``--dask`` addresses, the arena's speed bound and a property test of its trajectories).

Packages are distributions on ``sys.path`` (a module and its ``.dist-info``), which
``importlib.metadata`` finds as it finds an installed package.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import pytest

from ncs_des.cli import main
from ncs_des.config.loading import load, scenario_from_dict
from ncs_des.errors import ScenarioError

from helpers import InertAgent
from test_plugins import install

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "scenarios"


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
    assert refused(woods(choice, {"allowing": {"rate": 0.1}})).startswith(
        "s.toml: params.allowing.rate: unknown key"
    )  # the alias only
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


@pytest.mark.parametrize("name", sorted(p.stem for p in SCENARIOS.glob("*.toml")))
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


# ======================================================= section 4: combination checks at validate
def shipped_with(name, *sets) -> str:
    """A shipped scenario's text with ``KEY=VALUE`` lines appended to their tables."""
    text = (SCENARIOS / f"{name}.toml").read_text()
    for item in sets:
        key, value = item.split("=", 1)
        table, leaf = key.rsplit(".", 1)
        text = text.replace(f"[{table}]\n", f"[{table}]\n{leaf} = {value}\n", 1)
    return text


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (shipped_with("woods1", 'learner.plugins.select_action="roulette_controls"'),
         "plugin 'roulette_controls' (package ncs-des): learner.plugins.select_action = \"roulette_controls\": "
         "the world takes 0 controls"),
        ((SCENARIOS / "phototaxis-continuous.toml").read_text().replace('turn = "controlled"', 'turn = "fixed"'),
         "the world takes 0 controls"),
        (shipped_with("woods1", 'learner.plugins.reinforce="zcs_rbf_gradient"'), 'needs representation = "rbf"'),
        ('[world]\nkind = "arena"\n[learner.plugins]\nreinforce = "tncs_rbf_gradient"\n',
         "plugin 'tncs_rbf_gradient' (package ncs-des): learner.plugins.reinforce = 'tncs_rbf_gradient': "
         "needs representation"),
    ],
)  # fmt: skip
def test_a_combination_is_refused_at_validate_naming_the_file_and_leaving_nothing(
    tmp_path, capsys, monkeypatch, text, expected
):
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "s.toml"
    path.write_text(text)
    line = one_error(capsys, ["validate", path])
    assert line.startswith(f"ncs-des: error: {path}: ") and expected in line, line
    assert one_error(capsys, ["run", path, "-o", "out.h5", "--no-progress"]) == line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]  # no history, no partial folder, no lock


CHECKED = """
    from ncs_des.plugins import Plugin, hookimpl

    class Picky(Plugin):
        name = "picky"

        @hookimpl
        def ncs_select_action(self, learner, ctx):
            return 0

        @hookimpl
        def ncs_validate(self, scenario, world, n_outputs, genes):
            if world.n_actions != 8:
                return (f"expected a world of 8 actions, got {world.n_actions} "
                        f"(n_outputs {n_outputs}, genes {sorted(genes)})")
            return None

    class Crashing(Plugin):
        name = "crashing"

        @hookimpl
        def ncs_trial_end(self, learner, record):
            pass

        @hookimpl
        def ncs_validate(self, world):
            raise RuntimeError("boom")
"""


@pytest.fixture
def checked(tmp_path, monkeypatch):
    install(
        tmp_path,
        monkeypatch,
        "checked_mod",
        CHECKED,
        "ncs_checked",
        "picky = checked_mod:Picky\ncrashing = checked_mod:Crashing\n",
    )
    yield
    sys.modules.pop("checked_mod", None)


def test_any_plugin_can_refuse_a_combination_through_ncs_validate(checked, capsys):
    woods1, arena = SCENARIOS / "woods1.toml", SCENARIOS / "phototaxis.toml"
    assert main(["validate", str(woods1), "--set", "learner.plugins.select_action=picky"]) == 0  # Woods1: 8 actions
    capsys.readouterr()
    line = one_error(capsys, ["validate", arena, "--set", "learner.plugins.select_action=picky"])
    assert line == (f"ncs-des: error: {arena}: plugin 'picky' (package ncs-checked): expected a world of 8 actions, "
                    f"got 3 (n_outputs 3, genes ['centres', 'spreads', 'w_out'])")  # fmt: skip
    line = one_error(capsys, ["validate", woods1, "--set", 'record.observers=["crashing"]'])
    assert line.startswith(f"ncs-des: error: {woods1}: plugin 'crashing' (package ncs-checked): ncs_validate failed: "
                           "RuntimeError: boom"), line  # fmt: skip


# ================================================================ section 6: counts
HUGE = 2**70


@pytest.mark.parametrize(
    ("key", "value", "expected"),
    [
        ("run.runs", 1_000_000_000, "run.runs: Input should be less than or equal to 10000"),
        ("run.runs", HUGE, "run.runs: Input should be less than or equal to 10000"),
        ("run.trials", HUGE, "run.trials: Input should be less than or equal to 1000000000"),
        ("run.max_steps_per_trial", HUGE, "run.max_steps_per_trial: Input should be less than or equal to 1000000000"),
        ("record.flush_every", HUGE, "record.flush_every: Input should be less than or equal to 1000000"),
        ("record.snapshot_every", HUGE, "record.snapshot_every: Input should be less than or equal to 1000000000"),
        (
            "record.checkpoint_seconds",
            1e308,
            "record.checkpoint_seconds: Input should be less than or equal to 1000000000",
        ),
        ("learner.hidden_max", HUGE, "learner.hidden_max: with 1,180,591,620,717,411,303,424, a run needs about"),
        ("world.max_trial_seconds", 1e308, "world.max_trial_seconds: Input should be less than or equal to 1000000"),
        ("world.width", 1e308, "world.width: Input should be less than or equal to 1000"),
        ("world.bump_reverse", 1e308, "world.bump_reverse: Input should be less than or equal to 1000"),
        ("world.max_action_ms", HUGE, "world.max_action_ms: Input should be less than or equal to 3600000"),
    ],
)
def test_every_count_has_a_maximum_checked_at_validate_in_under_a_second(capsys, key, value, expected):
    start = time.process_time()
    line = one_error(capsys, ["validate", SCENARIOS / "phototaxis.toml", "--set", f"{key}={value}"])
    assert time.process_time() - start < 1.0
    assert f": {expected} " in line, line


def test_runs_from_the_command_line_have_the_same_maximum(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    line = one_error(capsys, ["run", SCENARIOS / "woods1.toml", "-o", "x.h5", "--runs", "1000000000", "--no-progress"])
    assert "run.runs: Input should be less than or equal to 10000" in line
    assert list(tmp_path.iterdir()) == []


def study(tmp_path, replicates, grid) -> Path:
    lines = [f'scenario = "{SCENARIOS / "woods1.toml"}"', f"replicates = {replicates}", "[grid]"]
    lines += [f'"{k}" = {v}' for k, v in grid.items()]
    path = tmp_path / "study.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_a_studys_replicates_and_point_count_are_checked_before_any_point_is_built(tmp_path, capsys, monkeypatch):
    import ncs_des.studies.study as study_module

    built = []
    monkeypatch.setattr(study_module, "load", lambda *a, **k: built.append(a) or pytest.fail("a point was built"))
    values = "[" + ", ".join(f"{0.5 + i / 2000}" for i in range(1000)) + "]"
    start = time.process_time()
    line = one_error(
        capsys, ["sweep", study(tmp_path, 3, {"learner.tau": values, "learner.beta": values}), "-o", tmp_path / "out"]
    )
    assert time.process_time() - start < 1.0 and not built
    assert line.endswith("study.toml: 1000 x 1000 = 1,000,000 points, more than the 10,000 a study may have "
                         "(docs/parameters.md): split it"), line  # fmt: skip
    line = one_error(
        capsys, ["sweep", study(tmp_path, 1_000_000_000, {"learner.tau": "[0.1]"}), "-o", tmp_path / "out"]
    )
    assert line.endswith("study.toml: replicates: Input should be less than or equal to 10000 (got 1000000000)"), line
    assert not (tmp_path / "out").exists()


# ========================================================= section 6: gymnasium and --dask
@pytest.mark.parametrize(
    ("value", "expected"),
    [
        ('world.kwargs.map_name="9x9"', "kwargs: 'FrozenLake-v1' refused them (KeyError: '9x9')"),
        ('world.kwargs.desc=["SFF", "FG"]', "kwargs: 'FrozenLake-v1' refused them (ValueError: "),
        ("world.kwargs.max_episode_steps=0",
         "world.kwargs.max_episode_steps: expected a whole number of steps from 1 to 1,000,000,000 (got 0)"),
        ("world.kwargs.max_episode_steps=1.5", "world.kwargs.max_episode_steps: expected a whole number of steps"),
        ('world.kwargs.render_mode="human"', "world.kwargs.render_mode: a run draws nothing: expected none, or one of "
                                             "'rgb_array', 'ansi' (got 'human')"),
    ],
)  # fmt: skip
def test_gymnasium_arguments_are_refused_at_validate(capsys, value, expected):
    line = one_error(capsys, ["validate", SCENARIOS / "frozenlake.toml", "--set", value])
    assert expected in line, line


def test_gymnasium_arguments_that_make_do_take_still_validate(capsys):
    sets = ["--set", "world.kwargs.max_episode_steps=50", "--set", 'world.kwargs.render_mode="rgb_array"']
    assert main(["validate", str(SCENARIOS / "frozenlake.toml"), *sets]) == 0


@pytest.mark.parametrize(
    ("address", "why"),
    [("not a url", "no host and port"), ("tcp://10.0.0.1", "no host and port"), ("http://h:8786", "not 'http'"),
     ("tcp://h:0", "not '0'"), ("h:70000", "not '70000'")],
)  # fmt: skip
def test_a_dask_address_is_checked_before_the_study_is_read(tmp_path, capsys, address, why):
    line = one_error(capsys, ["sweep", tmp_path / "missing.toml", "-o", tmp_path / "out", "--dask", address])
    assert line == (f"ncs-des: error: --dask {address!r}: expected a scheduler address [SCHEME://]HOST:PORT, "
                    f"e.g. tcp://127.0.0.1:8786 ({why})") or why in line, line  # fmt: skip
    assert why in line and not (tmp_path / "out").exists()


def test_a_well_formed_dask_address_passes_the_check():
    from ncs_des.studies.dask_address import check_address

    for address in ("tcp://127.0.0.1:8786", "localhost:8786", "tls://sched.example.org:8786", "tcp://[::1]:8786"):
        check_address(address)


# ============================================================ section 6: arena physics
@pytest.mark.parametrize(("speed", "ok"), [(0.122, True), (0.36, True), (0.37, False), (20.0, False), (1e6, False)])
def test_a_speed_that_could_pass_a_wall_is_refused(capsys, speed, ok):
    """The stepped arena's bound: speed <= robot_radius / 2 x (1 - 0.9^(60 dt)) / dt, 0.368 m/s with the defaults."""
    argv = ["validate", SCENARIOS / "phototaxis-obstacle.toml", "--set", "world.physics=stepped",
            "--set", f"world.speed={speed}"]  # fmt: skip
    if ok:
        assert main([str(a) for a in argv]) == 0
        return
    line = one_error(capsys, argv)
    assert f"world.speed: {speed} m/s moves the robot" in line and "need speed <= 0.368 m/s" in line, line


def test_a_reflex_of_too_many_physics_steps_is_refused(capsys):
    argv = ["validate", SCENARIOS / "phototaxis.toml", "--set", "world.physics=stepped", "--set", "world.speed=1e-9"]
    line = one_error(capsys, argv)
    assert "world.speed: a reflex would take 15,707,963,268 physics steps" in line, line


@pytest.mark.parametrize("speed", [0.37, 20.0, 1e6, 1e-9])
def test_the_event_arena_takes_speeds_the_stepped_one_refuses(speed):
    """The event arena finds contacts exactly and steps nothing: neither bound applies to it."""
    argv = ["validate", SCENARIOS / "phototaxis-obstacle.toml", "--set", f"world.speed={speed}"]
    assert main([str(a) for a in argv]) == 0


from hypothesis import HealthCheck, assume, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


class Wanders(InertAgent):
    """An agent of random actions (and turn sharpnesses), each dropped at a sample with chance 1/4."""

    def __init__(self, seed: int, controls: bool):
        import numpy as np

        self.rng, self.controls = np.random.default_rng(seed), controls

    def decide(self, x, explore, trial, time):
        import numpy as np

        from ncs_des.kernel.outcomes import StepContext

        ctx = StepContext(x)
        ctx.action = int(self.rng.integers(3))
        ctx.controls = (float(self.rng.random()),) if self.controls else None
        ctx.match = ctx.match_actions = ctx.action_set = np.empty(0, dtype=np.int64)
        return ctx

    def continue_action(self, ctx, x):
        return bool(self.rng.random() < 0.75)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    physics=st.sampled_from(["events", "stepped"]),
    speed_share=st.floats(0.05, 1.0),
    reverse=st.sampled_from([0.0, 0.1]),
    radius=st.floats(0.05, 0.3),
    dt_ms=st.sampled_from([1, 5, 10, 20]),
    width=st.floats(1.2, 3.0),
    height=st.floats(1.0, 2.5),
    box=st.booleans(),
    turn=st.sampled_from(["fixed", "controlled"]),
    seed=st.integers(0, 2**32 - 1),
)
def test_every_logged_trajectory_stays_inside_the_arena(
    physics, speed_share, reverse, radius, dt_ms, width, height, box, turn, seed
):
    """Over valid settings up to the stepped arena's speed bound (``speed_share`` of
    it), with and without a reversal after a bump, actions chosen at random and run
    through the kernel: every logged pose keeps the robot's centre inside the walls
    and outside the box, less half its radius in the stepped arena (the most overlap
    the bound allows), less a nanometre in the event arena (its contacts are exact)."""
    import numpy as np
    from pydantic import ValidationError

    from ncs_des.kernel.simulation import Observers, Plan, simulate
    from ncs_des.worlds.arena.config import ArenaConfig
    from ncs_des.worlds.arena.geometry import max_speed
    from ncs_des.worlds.arena.world import PhototaxisWorld

    speed = speed_share * max_speed(radius, dt_ms)
    try:
        cfg = ArenaConfig(kind="arena", physics=physics, speed=speed, bump_reverse=reverse, robot_radius=radius,
                          physics_dt_ms=dt_ms, width=width, height=height, box=box, box_size=(0.3, 0.3), turn=turn,
                          sample_period_ms=100 * dt_ms, max_action_ms=200 * dt_ms,
                          max_trial_seconds=400 * dt_ms / 1000)  # fmt: skip
    except ValidationError:
        assume(False)
    world = PhototaxisWorld(cfg)
    paths = []
    observers = Observers(trial_end=lambda learner, record: paths.append(record["trajectory"]))
    simulate(world, Wanders(seed, turn == "controlled"), Plan(trials=2, max_steps_per_trial=40), observers=observers)
    slack = radius / 2 if physics == "stepped" else 1e-9  # the most a contact may overlap
    cx, cy = width / 2, height / 2
    for path in paths:
        x, y = path[:, 1], path[:, 2]
        assert (x >= radius - slack).all() and (x <= width - radius + slack).all(), (x.min(), x.max())
        assert (y >= radius - slack).all() and (y <= height - radius + slack).all(), (y.min(), y.max())
        if box:
            dx, dy = np.maximum(np.abs(x - cx) - 0.15, 0), np.maximum(np.abs(y - cy) - 0.15, 0)
            assert (np.hypot(dx, dy) >= radius - slack).all()


@pytest.mark.slow
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    speed=st.floats(0.3, 3.0),
    reverse=st.sampled_from([0.0, 0.05, 0.1]),
    radius=st.floats(0.05, 0.3),
    width=st.floats(1.2, 3.0),
    height=st.floats(1.0, 2.5),
    box=st.booleans(),
    turn=st.sampled_from(["fixed", "controlled"]),
    seed=st.integers(0, 2**32 - 1),
)
def test_the_event_arena_never_overlaps_a_wall_or_the_box_between_its_contacts(
    speed, reverse, radius, width, height, box, turn, seed
):
    """The event arena at any speed (no bound applies to it), sampled every millisecond, so
    that a contact it failed to predict would show as the robot's centre past a wall or in
    the box at the next sample: every logged pose keeps within a nanometre of the walls' and
    the box's capsules."""
    import numpy as np
    from pydantic import ValidationError

    from ncs_des.kernel.simulation import Observers, Plan, simulate
    from ncs_des.worlds.arena.config import ArenaConfig
    from ncs_des.worlds.arena.world import PhototaxisWorld

    try:
        cfg = ArenaConfig(kind="arena", speed=speed, bump_reverse=reverse, robot_radius=radius, width=width,
                          height=height, box=box, box_size=(0.3, 0.3), turn=turn, sample_period_ms=1,
                          max_action_ms=400, max_trial_seconds=1.5)  # fmt: skip
    except ValidationError:
        assume(False)
    world = PhototaxisWorld(cfg)
    records = []
    observers = Observers(trial_end=lambda learner, record: records.append(record))
    simulate(world, Wanders(seed, turn == "controlled"), Plan(trials=2, max_steps_per_trial=2000), observers=observers)
    cx, cy = width / 2, height / 2
    for record in records:
        path = record["trajectory"]
        x, y = path[:, 1], path[:, 2]
        assert (x >= radius - 1e-9).all() and (x <= width - radius + 1e-9).all(), (x.min(), x.max())
        assert (y >= radius - 1e-9).all() and (y <= height - radius + 1e-9).all(), (y.min(), y.max())
        if box:
            dx, dy = np.maximum(np.abs(x - cx) - 0.15, 0), np.maximum(np.abs(y - cy) - 0.15, 0)
            assert (np.hypot(dx, dy) >= radius - 1e-9).all()
