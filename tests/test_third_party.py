"""Third-party distributions, built and installed with pip, driven through the command line.

``examples/ncs-plugin-example`` (the worked example of docs/plugins.md) is
installed with pip into a folder that the ``ncs-des`` subprocesses get on
``PYTHONPATH``, as a ``pip install`` puts a package on ``sys.path``.  The
packages with broken plugins are written here and installed the same way.
"""

from __future__ import annotations

import csv
import json
import re
import shutil
import sys
import textwrap
from pathlib import Path

import h5py
import numpy as np
import pytest

import ncs_des
from ncs_des import analysis
from ncs_des.worlds import WorldCheckError, check_world

from helpers import assert_usage_error, cli, pip_install, write_package

pytestmark = pytest.mark.slow  # pip installs packages and runs them in real processes

REPO = Path(__file__).resolve().parents[1]
EXAMPLE = REPO / "examples" / "ncs-plugin-example"

WOODS1 = """\
title = "a third-party stage"
[world]
kind = "grid"
map = "woods1"
[learner]
population = 200
[learner.plugins]
select_action = "SELECT"
[run]
trials = 120
exploit_trials = 0
runs = 1
seed = 3
max_steps_per_trial = 200
"""


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The example package, installed with pip."""
    root = tmp_path_factory.mktemp("example")
    source = root / "src"
    shutil.copytree(EXAMPLE, source, ignore=shutil.ignore_patterns("build", "*.egg-info"))  # pip builds in place
    pip_install(source, root / "site")
    return root / "site"


BAD_HOOKS = textwrap.dedent(
    """
    from ncs_des.plugins import hookimpl


    class WrongArgument:
        name = "eager"

        @hookimpl
        def ncs_select_action(self, learner, context):
            return 0


    class Misspelt:
        name = "sloppy"

        @hookimpl
        def ncs_select_actoin(self, learner, ctx):
            return 0
    """
)


@pytest.fixture(scope="module")
def bad_site(tmp_path_factory):
    """A package whose hooks do not fit the contract, and one that does not import."""
    root = tmp_path_factory.mktemp("bad")
    write_package(root / "hooks", "ncs-bad-hooks", {"bad_hooks": BAD_HOOKS},
                  {"ncs_des.plugins": {"eager": "bad_hooks:WrongArgument",
                                       "sloppy": "bad_hooks:Misspelt"}})  # fmt: skip
    write_package(root / "import", "ncs-broken-import", {"broken_import": "import no_such_module_here\n"},
                  {"ncs_des.plugins": {"broken": "broken_import:Plugin"}})  # fmt: skip
    pip_install(root / "hooks", root / "site")
    pip_install(root / "import", root / "site")
    return root / "site"


@pytest.fixture(scope="module")
def shadow_site(tmp_path_factory):
    """A package with a plugin named like a built-in (``roulette``)."""
    root = tmp_path_factory.mktemp("shadow")
    source = "from ncs_des.plugins import hookimpl\n\n\nclass North:\n    name = 'roulette'\n\n" \
             "    @hookimpl\n    def ncs_select_action(self, learner, ctx):\n        return 0\n"  # fmt: skip
    write_package(root / "src", "ncs-shadow", {"shadow": source}, {"ncs_des.plugins": {"roulette": "shadow:North"}})
    pip_install(root / "src", root / "site")
    return root / "site"


def scenario(folder: Path, select="roulette", extra="") -> Path:
    path = folder / "s.toml"
    path.write_text(WOODS1.replace("SELECT", select) + extra, encoding="utf-8")
    return path


def listing(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def steps_of(path: Path) -> np.ndarray:
    return analysis.trials(path, "steps")[0]


# ------------------------------------------------------------ the example
def test_the_example_is_listed_with_its_package_and_parameters(site, tmp_path):
    proc = cli(tmp_path, "plugins", path=site)
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert "epsilon_greedy                     ncs-plugin-example 0.1.0" in out
    assert "params.epsilon_greedy.epsilon  float in [0, 1] = 0.1" in out
    assert "tournament                         ncs-plugin-example 0.1.0" in out
    assert (
        "trial_log                          ncs-plugin-example 0.1.0\n"
        "        (ncs_checkpoint, ncs_restore, ncs_run_end, ncs_run_start, ncs_trial_end)"
        in out
    )
    assert "corridor (ncs-plugin-example 0.1.0): changes flip_food" in out


def test_a_parameter_from_the_scenario_or_from_set_changes_behaviour(site, tmp_path):
    greedy = scenario(tmp_path, "epsilon_greedy", "[params.epsilon_greedy]\nepsilon = 1.0\n")
    for out, sets in (("file.h5", []), ("set.h5", ["--set", "params.epsilon_greedy.epsilon=0.0"])):
        proc = cli(tmp_path, "run", greedy.name, "-o", out, "--no-progress", *sets, path=site)
        assert proc.returncode == 0, proc.stderr
    other = tmp_path / "zero"
    other.mkdir()
    scenario(other, "epsilon_greedy", "[params.epsilon_greedy]\nepsilon = 0.0\n")
    assert cli(other, "run", "s.toml", "-o", "zero.h5", "--no-progress", path=site).returncode == 0
    random_choice, greedy_choice = steps_of(tmp_path / "file.h5"), steps_of(tmp_path / "set.h5")
    # the value set with --set is the value written in the file: the same run, bit for bit
    assert np.array_equal(greedy_choice, steps_of(other / "zero.h5"))
    assert not np.array_equal(random_choice, greedy_choice)  # the value changes what the run does
    for path, epsilon in ((tmp_path / "file.h5", 1.0), (tmp_path / "set.h5", 0.0)):
        assert analysis.resolved_scenario(path)["params"]["epsilon_greedy"] == {"epsilon": epsilon}
        served = analysis.plugins_used(path)["stages"]["select_action"]
        assert served == {"plugin": "epsilon_greedy", "package": "ncs-plugin-example", "version": "0.1.0"}


def test_a_bad_parameter_is_one_line_and_no_file(site, tmp_path):
    scenario(tmp_path, "epsilon_greedy")
    line = assert_usage_error(
        cli(tmp_path, "run", "s.toml", "-o", "o.h5", "--set", "params.epsilon_greedy.epsilon=2", path=site)
    )
    assert line == (
        "ncs-des: error: s.toml (with --set params.epsilon_greedy.epsilon): "
        "params.epsilon_greedy.epsilon: Input should be less than or equal to 1 (got 2)"
    )
    assert listing(tmp_path) == ["s.toml"]


def test_an_observer_selected_in_record_runs_in_every_replicate(site, tmp_path):
    extra = '[record]\nobservers = ["trial_log"]\n[params.trial_log]\npath = "log-{run}.csv"\n'
    scenario(tmp_path, "roulette", extra)
    proc = cli(tmp_path, "run", "s.toml", "-o", "o.h5", "--no-progress", "--runs", "2", "--jobs", "2", path=site)
    assert proc.returncode == 0, proc.stderr
    for run in (0, 1):
        with open(tmp_path / f"log-{run}.csv", newline="") as f:
            rows = list(csv.DictReader(f))
        assert [int(r["trial"]) for r in rows] == list(range(120))
        assert [int(r["steps"]) for r in rows] == analysis.trials(tmp_path / "o.h5", "steps")[run].astype(int).tolist()
    assert analysis.plugins_used(tmp_path / "o.h5")["observers"] == [
        {"plugin": "trial_log", "package": "ncs-plugin-example", "version": "0.1.0"}
    ]


CORRIDOR = """\
[world]
kind = "corridor"
length = 5
[learner]
population = 100
hidden = 2
hidden_max = 2
[run]
trials = 200
exploit_trials = 20
runs = 1
[[changes]]
at_trial = 100
kind = "flip_food"
"""


def test_a_world_kind_from_a_package_runs_with_its_own_keys_and_changes(site, tmp_path):
    (tmp_path / "c.toml").write_text(CORRIDOR, encoding="utf-8")
    proc = cli(tmp_path, "run", "c.toml", "-o", "c.h5", "--no-progress", path=site)
    assert proc.returncode == 0, proc.stderr
    with h5py.File(tmp_path / "c.h5", "r") as f:
        assert f.attrs["world_kind"] == "corridor" and f.attrs["tick_seconds"] == 1.0
        assert f.attrs["optimal_steps"] == 2.5  # food at the east end: 4, 3, 2, 1 steps
        assert f["runs/0"].attrs["optimal_steps"] == 2.5  # after the flip, the same by symmetry
    steps = steps_of(tmp_path / "c.h5")
    assert steps[-20:].mean() < 4  # the exploit phase finds the food after the flip
    bad_key = CORRIDOR.replace("length = 5", "lenght = 5")
    (tmp_path / "c.toml").write_text(bad_key, encoding="utf-8")
    assert (
        assert_usage_error(cli(tmp_path, "validate", "c.toml", path=site))
        == "ncs-des: error: c.toml: world.lenght: unknown key (did you mean 'length'?)"
    )
    wrong_change = CORRIDOR.replace('kind = "flip_food"', 'kind = "move_food"\nto = [0, 0]')
    (tmp_path / "c.toml").write_text(wrong_change, encoding="utf-8")
    assert assert_usage_error(cli(tmp_path, "validate", "c.toml", path=site)) == (
        "ncs-des: error: c.toml: changes.0.kind: 'move_food' does not apply to corridor worlds "
        "(expected one of: flip_food)"
    )


@pytest.fixture
def example_modules(site, monkeypatch):
    monkeypatch.syspath_prepend(str(site))
    yield
    for name in [m for m in sys.modules if m.startswith("ncs_plugin_example")]:
        sys.modules.pop(name)


def test_the_corridor_passes_check_world(example_modules):
    from ncs_plugin_example.corridor import Corridor, CorridorConfig

    cfg = CorridorConfig(kind="corridor", length=7)
    check_world(
        Corridor.from_config(cfg, ".", np.random.default_rng(4)),
        twin=Corridor.from_config(cfg, ".", np.random.default_rng(4)),
    )


def test_epsilon_greedy_explores_among_the_advocated_actions(example_modules):
    from types import SimpleNamespace

    from ncs_plugin_example.selection import EpsilonGreedy

    from ncs_des.kernel.outcomes import StepContext

    learner = SimpleNamespace(pop=SimpleNamespace(fitness=np.array([5.0, 1.0, 1.0, 2.0])), n_actions=8,
                              rng=np.random.default_rng(1))  # fmt: skip
    ctx = StepContext(explore=True)
    ctx.match, ctx.match_actions = np.array([0, 1, 2, 3]), np.array([6, 2, 2, 4])  # sums: 6 -> 5, 2 -> 2, 4 -> 2
    greedy = EpsilonGreedy(EpsilonGreedy.Params(epsilon=0.0))
    assert {greedy.ncs_select_action(learner=learner, ctx=ctx) for _ in range(200)} == {6}
    random = EpsilonGreedy(EpsilonGreedy.Params(epsilon=1.0))
    picks = np.array([random.ncs_select_action(learner=learner, ctx=ctx) for _ in range(3000)])
    assert set(picks.tolist()) == {2, 4, 6}  # only advocated actions
    assert all(abs((picks == a).mean() - 1 / 3) < 0.04 for a in (2, 4, 6))  # uniformly
    ctx.explore = False  # the exploit phase is greedy whatever epsilon is
    assert {random.ncs_select_action(learner=learner, ctx=ctx) for _ in range(200)} == {6}


def test_tournament_of_the_fittest(example_modules):
    from types import SimpleNamespace

    from ncs_plugin_example.selection import TournamentParents

    fitness = np.ones(100)
    fitness[17] = 1000.0
    learner = SimpleNamespace(pop=SimpleNamespace(fitness=fitness, size=100), rng=np.random.default_rng(0))
    one = TournamentParents(TournamentParents.Params(size=1)).ncs_select_parents(learner=learner, n=2000)
    big = TournamentParents(TournamentParents.Params(size=50)).ncs_select_parents(learner=learner, n=2000)
    assert abs((one == 17).mean() - 0.01) < 0.01  # size 1: uniform
    assert abs((big == 17).mean() - (1 - 0.99**50)) < 0.03  # rule 17 wins every tournament it is drawn into


# --------------------------------------------------------- broken packages
@pytest.mark.parametrize(
    "name, problem",
    [
        ("eager", "ncs_select_action(learner, context): argument 'context' not in the hook's specification "
                  "ncs_select_action(learner, ctx)"),
        ("sloppy", "'ncs_select_actoin' is not an ncs-des hook (did you mean 'ncs_select_action'?)"),
    ],
)  # fmt: skip
def test_a_hook_that_does_not_fit_is_refused_before_anything_is_written(bad_site, tmp_path, name, problem):
    scenario(tmp_path, name)
    expected = (
        f"ncs-des: error: s.toml: learner.plugins.select_action: plugin {name!r} (package ncs-bad-hooks): {problem}"
    )
    assert assert_usage_error(cli(tmp_path, "validate", "s.toml", path=bad_site)) == expected
    assert assert_usage_error(cli(tmp_path, "run", "s.toml", "-o", "o.h5", path=bad_site)) == expected
    assert listing(tmp_path) == ["s.toml"]  # no o.h5, no o.h5.partial


def test_plugins_lists_what_cannot_be_used_and_why(bad_site, tmp_path):
    proc = cli(tmp_path, "plugins", path=bad_site)
    assert proc.returncode == 0, proc.stderr
    unusable = proc.stdout.split("Not usable:")[1]
    assert (
        "plugin 'eager' (package ncs-bad-hooks) 0.1: ncs_select_action(learner, context): argument 'context'"
        in unusable
    )
    assert "plugin 'sloppy' (package ncs-bad-hooks) 0.1: 'ncs_select_actoin' is not an ncs-des hook" in unusable
    assert ("plugin 'broken' (package ncs-broken-import) 0.1: failed to import broken_import:Plugin: "
            "ModuleNotFoundError: No module named 'no_such_module_here'") in unusable  # fmt: skip
    # and a scenario that does not select them runs
    scenario(tmp_path, "roulette")
    assert cli(tmp_path, "validate", "s.toml", path=bad_site).returncode == 0


def test_a_name_collision_is_refused_until_the_package_is_named(shadow_site, tmp_path):
    scenario(tmp_path, "roulette")
    line = assert_usage_error(cli(tmp_path, "run", "s.toml", "-o", "o.h5", path=shadow_site))
    assert line == (
        "ncs-des: error: s.toml: learner.plugins.select_action: plugin name 'roulette' is ambiguous: "
        f"ncs-des {ncs_des.__version__} and ncs-shadow 0.1 both provide it; "
        "select 'ncs-des:roulette' or 'ncs-shadow:roulette'"
    )
    assert listing(tmp_path) == ["s.toml"]
    listed = cli(tmp_path, "plugins", path=shadow_site).stdout
    assert f"roulette: ncs-des:roulette ({ncs_des.__version__}), ncs-shadow:roulette (0.1)" in listed
    for ref, package in (("ncs-shadow:roulette", "ncs-shadow"), ("ncs-des:roulette", "ncs-des")):
        scenario(tmp_path, ref)
        out = f"{package}.h5"
        assert cli(tmp_path, "run", "s.toml", "-o", out, "--no-progress", path=shadow_site).returncode == 0
        assert analysis.plugins_used(tmp_path / out)["stages"]["select_action"]["package"] == package
    # the package's plugin always moves north: no trial reaches the food (see test_plugins)
    assert (steps_of(tmp_path / "ncs-shadow.h5") == 200).all()
    assert steps_of(tmp_path / "ncs-des.h5").mean() < 50


def test_check_world_catches_a_broken_world(example_modules):
    from ncs_plugin_example.corridor import Corridor, CorridorConfig

    class Leaky(Corridor):
        def observe(self):
            return self._inputs[self.pos][:-1]  # one input short

    with pytest.raises(
        WorldCheckError,
        match=r"Leaky\.observe\(\) returned a bad observation: expected shape \(7,\) \(n_inputs\), got shape \(6,\)",
    ):
        check_world(Leaky.from_config(CorridorConfig(kind="corridor", length=7), ".", np.random.default_rng(0)))


def test_history_of_a_package_world_summarises(site, tmp_path):
    (tmp_path / "c.toml").write_text(
        CORRIDOR.replace("trials = 200", "trials = 60").replace("at_trial = 100", "at_trial = 30")
    )
    assert cli(tmp_path, "run", "c.toml", "-o", "c.h5", "--no-progress", path=site).returncode == 0
    proc = cli(tmp_path, "summary", "c.h5", path=site)
    assert proc.returncode == 0 and "optimum 2.500" in proc.stdout, proc.stdout + proc.stderr
    assert json.loads(h5py.File(tmp_path / "c.h5", "r").attrs["plugins"])["stages"]["representation"]["plugin"] == "mlp"


def test_the_observers_file_is_that_of_one_run_across_a_resume(site, tmp_path, monkeypatch):
    """trial_log saves how far its file goes at each checkpoint (its ncs_checkpoint),
    and a resumed run cuts it back there: the log of a stopped and resumed run
    is the log of an uninterrupted one."""
    monkeypatch.syspath_prepend(str(site))
    monkeypatch.chdir(tmp_path)
    from ncs_des.config.loading import load
    from ncs_des.history.segments import write_root
    from ncs_des.runs.keeper import record_run

    extra = '[record]\nobservers = ["trial_log"]\ncheckpoint_every = 25\n[params.trial_log]\npath = "log-{run}.csv"\n'
    scenario(tmp_path, "roulette", extra)
    logs = {}
    for name, stops in (("plain", ()), ("resumed", (30, 41))):
        loaded = load(tmp_path / "s.toml")
        partial = tmp_path / f"{name}.partial"
        partial.mkdir()
        write_root(partial, loaded, 1)
        for stop_at in stops:  # stop (at a checkpoint) after this many more trials
            calls = []
            assert not record_run(
                loaded,
                0,
                partial,
                stop_requested=lambda calls=calls, stop_at=stop_at: calls.append(1) or len(calls) >= stop_at,
            )
        assert record_run(loaded, 0, partial)
        logs[name] = (tmp_path / "log-0.csv").read_text()
    assert logs["resumed"] == logs["plain"]
    assert len(logs["plain"].splitlines()) == 121  # the header and one line per trial
    for name in [m for m in sys.modules if m.startswith("ncs_plugin_example")]:
        sys.modules.pop(name)


# --------------------------------------------------- a plugin that crashes
CRASHY = textwrap.dedent(
    """
    from ncs_des.plugins import hookimpl


    class Crashy:
        '''Chooses action 0 until the learner has taken 3,000 steps, then divides by zero.'''

        name = "crashy"

        @hookimpl
        def ncs_select_action(self, learner, ctx):
            if learner.step_count > 3000:
                return 1 // 0
            return 0
    """
)


@pytest.fixture(scope="module")
def crashy_site(tmp_path_factory):
    root = tmp_path_factory.mktemp("crashy")
    write_package(root / "src", "ncs-crashy", {"crashy": CRASHY}, {"ncs_des.plugins": {"crashy": "crashy:Crashy"}})
    pip_install(root / "src", root / "site")
    return root / "site"


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_an_exception_in_a_run_is_one_line_with_status_1_and_names_the_partial(crashy_site, tmp_path, jobs):
    """After validation, a plugin's exception ends the run with one line
    (what, where in the plugin, where the partial history is), status 1; the
    flushed trials stay readable; --debug shows the traceback instead."""
    scenario(tmp_path, "crashy", "[record]\nflush_every = 5\n")
    sets = ["--set", "run.runs=2", "--set", "learner.population=50"]
    proc = cli(tmp_path, "run", "s.toml", "-o", "c.h5", "--no-progress", "--jobs", jobs, *sets, path=crashy_site)
    assert proc.returncode == 1, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert re.search(r"^ncs-des: error: run failed: (run \d: )?ZeroDivisionError: integer division or modulo by zero "
                     r"\(at .*crashy\.py:\d+\); what the run wrote is in .*c\.h5\.partial",
                     lines[0]), lines[0]  # fmt: skip
    assert analysis.trials(tmp_path / "c.h5.partial", "steps").shape[1] > 0  # its flushed rows are there
    again = cli(
        tmp_path, "run", "s.toml", "-o", "d.h5", "--no-progress", "--jobs", jobs, "--debug", *sets, path=crashy_site
    )
    assert again.returncode == 1 and "Traceback" in again.stderr and "ZeroDivisionError" in again.stderr


@pytest.mark.parametrize("executor", [["--jobs", "1"], ["--jobs", "2"], ["--dask", "--jobs", "2"]])
def test_a_sweep_whose_point_crashes_names_that_points_history(crashy_site, tmp_path, executor):
    """A study of two listed points, the second with the crashing plugin: the
    one line names the history and run that failed, in this process, in a
    worker process and on a Dask worker."""
    (tmp_path / "plain.toml").write_text(WOODS1.replace("SELECT", "roulette"), encoding="utf-8")
    scenario(tmp_path, "crashy")
    (tmp_path / "study.toml").write_text(
        'scenario = "plain.toml"\nreplicates = 2\n[set]\n"learner.population" = 50\n'
        '[[points]]\nname = "plain"\n[[points]]\nname = "crashy"\nscenario = "s.toml"\n', encoding="utf-8")  # fmt: skip
    proc = cli(tmp_path, "sweep", "study.toml", "-o", "out", "--no-progress", *executor, path=crashy_site)
    assert proc.returncode == 1, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert re.search(r"^ncs-des: error: sweep failed: point-001\.h5 run [01]: "
                     r"ZeroDivisionError: integer division or modulo "
                     r"by zero \(at .*crashy\.py:\d+\); what the run wrote is in out \(the same command continues it\)",
                     lines[0]), lines[0]  # fmt: skip
