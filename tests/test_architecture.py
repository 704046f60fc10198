"""The package's layers hold (docs/architecture.md): import-linter's contracts pass, every
subpackage imports on its own, a scenario imports only the world kind it names, a
function-level import says why it is late, and the old import paths of moved names still
work, with a DeprecationWarning."""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "ncs_des"

#: modules whose function-level imports need no ``# lazy:`` comment each, and why
LATE_BY_DESIGN = {
    "ncs_des": "the API functions import their packages when called: `import ncs_des` stays cheap",
    "ncs_des.cli.main": "each command imports its own modules when it runs: `ncs-des --help` starts fast",
    "ncs_des.runs.worker": "a worker process installs its signal handlers before importing the run's modules",
}


def _run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)


def test_the_import_contracts_hold():
    pytest.importorskip("importlinter")
    lint = Path(sys.executable).with_name("lint-imports")
    if not lint.exists():
        pytest.skip("lint-imports is not installed beside this Python")
    done = subprocess.run([str(lint), "--no-cache"], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    assert "2 kept, 0 broken" in done.stdout


def _subpackages() -> list[str]:
    names = [p.name for p in PACKAGE.iterdir() if (p / "__init__.py").exists()]
    names += [p.parent.name + "." + p.name for p in PACKAGE.glob("*/*") if (p / "__init__.py").exists()]
    names += [p.stem for p in PACKAGE.glob("*.py") if p.stem not in ("__init__", "__main__")]  # the leaves, agent
    return sorted(names)


def test_there_are_subpackages_to_import():
    assert {"kernel", "learner", "plugins", "worlds", "config", "worlds.arena", "plugins.builtin", "strict"} <= set(
        _subpackages()
    )


@pytest.mark.parametrize("name", _subpackages())
def test_every_subpackage_imports_alone(name):
    done = _run(f"import warnings; warnings.simplefilter('error', DeprecationWarning); import ncs_des.{name}")
    assert done.returncode == 0, done.stderr[-2000:]


def test_loading_woods1_imports_no_other_world_kind():
    done = _run("import sys\n"
                "from ncs_des.config.loading import load\n"
                "loaded = load('scenarios/woods1.toml', [])\n"
                "assert loaded.config.world.kind == 'grid'\n"
                "print(sorted(m for m in ('pymunk', 'gymnasium', 'ncs_des.worlds.arena', 'ncs_des.worlds.gymenv') "
                "if m in sys.modules))")  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == "[]"


def test_a_world_kind_is_imported_when_it_is_asked_for():
    done = _run("import sys\n"
                "from ncs_des.worlds.registry import world_class\n"
                "cls = world_class('arena')\n"
                "print(cls.__name__, 'pymunk' in sys.modules, 'ncs_des.worlds.gymenv' in sys.modules)")  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.split() == ["PhototaxisWorld", "True", "False"]


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _late_imports(path: Path):
    """(line, imported module) of each import statement inside a function of ``path``."""
    tree = ast.parse(path.read_text())
    module = _module_name(path)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    for fn in ast.walk(tree):
        if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        for node in ast.walk(fn):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    yield node, alias.name
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - node.level + 1]
                    yield node, ".".join(base + ([node.module] if node.module else []))
                else:
                    yield node, node.module or ""


def _counts(name: str) -> bool:
    """An import that must say why it is late: one of ncs_des, or of a package outside the standard library."""
    top = name.partition(".")[0]
    return top == "ncs_des" or top not in sys.stdlib_module_names


def test_every_function_level_import_says_why_it_is_late():
    unexplained = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if _module_name(path) in LATE_BY_DESIGN:
            continue
        lines = path.read_text().splitlines()
        for node, name in _late_imports(path):
            if not _counts(name):
                continue
            near = lines[node.lineno - 2 : node.end_lineno]  # the line above and the statement's own
            if not any("# lazy:" in line for line in near):
                unexplained.append(f"{path.relative_to(ROOT)}:{node.lineno} imports {name}")
    assert unexplained == [], "function-level imports without a '# lazy:' reason:\n" + "\n".join(unexplained)


def test_the_scan_sees_a_late_import():
    found = {name for _, name in _late_imports(PACKAGE / "envs" / "arena.py")}
    assert "ncs_des.plotting.arena" in found


def test_the_late_by_design_modules_exist():
    for name in LATE_BY_DESIGN:
        importlib.import_module(name)


#: old path, name, new path: each moved name is the same object at both
MOVED = [
    ("ncs_des.config.base", "Strict", "ncs_des.strict"),
    ("ncs_des.config.base", "invalid", "ncs_des.strict"),
    ("ncs_des.config.limits", "MAX_STEPS_PER_TRIAL", "ncs_des.limits"),
    ("ncs_des.config.files", "read_text", "ncs_des.textfiles"),
    ("ncs_des.learner.population", "GeneSpec", "ncs_des.rulebase"),
    ("ncs_des.learner.population", "Population", "ncs_des.rulebase"),
    ("ncs_des.worlds.base", "TimedWorld", "ncs_des.kernel.world"),
    ("ncs_des.worlds.base", "WorldConfig", "ncs_des.kernel.world"),
    ("ncs_des.worlds.changes", "ChangeSchedule", "ncs_des.kernel.changes"),
    ("ncs_des.worlds.changes", "replay", "ncs_des.kernel.changes"),
    ("ncs_des.distributions", "entry_points", "ncs_des.entrypoints"),
    ("ncs_des.distributions", "OWN_DIST", "ncs_des.entrypoints"),
    ("ncs_des.kernel.events", "Outcome", "ncs_des.kernel.outcomes"),
    ("ncs_des.kernel.events", "StepContext", "ncs_des.kernel.outcomes"),
    ("ncs_des.history.writer", "RunWriter", "ncs_des.history.segments"),
    ("ncs_des.history.writer", "write_root", "ncs_des.history.segments"),
    ("ncs_des.history.layout", "read_dataset", "ncs_des.history.guarded"),
]


@pytest.mark.parametrize("old, name, new", MOVED, ids=[f"{o}.{n}" for o, n, _ in MOVED])
def test_an_old_import_path_still_works_and_warns(old, name, new):
    module = importlib.import_module(old)
    with pytest.warns(DeprecationWarning, match=f"{old} moved to {new}"):
        value = getattr(module, name)
    assert value is getattr(importlib.import_module(new), name)


def test_an_old_path_answers_an_unknown_name_with_attribute_error():
    module = importlib.import_module("ncs_des.config.base")
    with pytest.raises(AttributeError, match="ncs_des.config.base"):
        module.no_such_name  # noqa: B018


def test_from_import_of_an_old_path_works():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        from ncs_des.config.base import Strict
    from ncs_des.strict import Strict as new

    assert Strict is new
    assert any(issubclass(w.category, DeprecationWarning) for w in caught)


def test_the_package_level_world_names_do_not_warn():
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        from ncs_des.kernel.world import World
        from ncs_des.worlds import ChangeBase
        from ncs_des.worlds import World as same
        from ncs_des.worlds.arena import PhototaxisWorld, optimal_time
    assert same is World and ChangeBase.__module__ == "ncs_des.kernel.changes"
    assert optimal_time.__module__ == PhototaxisWorld.__module__


def test_outcome_done_is_terminated_and_the_old_name_warns():
    from ncs_des.kernel.outcomes import Cause, Outcome

    goal = Outcome(1000.0, True, 1, Cause.GOAL)
    assert goal.terminated is True and goal._fields == ("reward", "terminated", "duration", "cause")
    with pytest.warns(DeprecationWarning, match="Outcome.done is now Outcome.terminated"):
        assert goal.done is True
    with pytest.warns(DeprecationWarning, match=r"Outcome\(done=...\) is now Outcome\(terminated=...\)"):
        old = Outcome(reward=1000.0, done=True, duration=1, cause=Cause.GOAL)
    assert old == goal and type(old) is Outcome
    assert Outcome(terminated=True) == Outcome(0.0, True)
    with pytest.raises(TypeError, match="unexpected keyword argument 'finished'"):
        Outcome(finished=True)


def test_outcome_keeps_its_tuple_behaviour():
    import pickle

    from ncs_des.kernel.outcomes import Cause, Outcome

    out = Outcome(0.5, False, 3, Cause.BUMP)
    reward, terminated, duration, cause = out
    assert (reward, terminated, duration, cause) == (0.5, False, 3, Cause.BUMP)
    assert type(out._replace(duration=4)) is Outcome and out._replace(duration=4).duration == 4
    assert pickle.loads(pickle.dumps(out)) == out and not out.truncated


def test_a_third_party_world_answering_done_still_runs():
    """A world written against the old name: ``Outcome(done=True)`` at the goal is accepted by the kernel's check."""
    from ncs_des.kernel.guard import outcome_problem
    from ncs_des.kernel.outcomes import Cause, Outcome

    with pytest.warns(DeprecationWarning):
        out = Outcome(reward=1.0, done=True, duration=1, cause=Cause.GOAL)
    assert outcome_problem(out, {Cause.GOAL, Cause.ACTION_END}) is None


def test_plugin_discovery_is_find_plugins_and_discover_still_works():
    from ncs_des.plugins import registry

    with pytest.warns(DeprecationWarning, match="discover is now find_plugins"):
        old = registry.discover
    assert old is registry.find_plugins
    assert "zcs_bucket_brigade" in {s.name for s in registry.find_plugins(installed=False).specs}


def test_the_two_run_indices_have_two_names(tmp_path):
    from ncs_des.history import assemble, reader

    (tmp_path / "runs" / "3").mkdir(parents=True)
    (tmp_path / "runs" / "1").mkdir()
    assert assemble.started_runs(tmp_path) == [1, 3]
    with pytest.warns(DeprecationWarning, match="run_indices is now started_runs"):
        assert assemble.run_indices is assemble.started_runs
    assert reader.run_indices.__module__ == "ncs_des.history.reader"


#: built-in plugin classes renamed after their plugins: (module, old, new)
RENAMED_CLASSES = [
    ("zcs", "ZCSReinforcement", "ZCSBucketBrigade"),
    ("tncs", "SemiMarkovReinforcement", "TNCSSemiMarkov"),
    ("tncs", "TrialEndGA", "TNCSTrialEndGA"),
    ("traces", "TraceReinforcement", "TNCSTraces"),
    ("gradient", "ZCSGradientReinforcement", "ZCSRBFGradient"),
    ("gradient", "SemiMarkovGradientReinforcement", "TNCSRBFGradient"),
    ("selection", "InverseFitnessDeletion", "InverseFitnessRouletteDeletion"),
    ("xcs", "PredictionArraySelection", "XCSPredictionArray"),
]


@pytest.mark.parametrize("module, old, new", RENAMED_CLASSES, ids=[o for _, o, _ in RENAMED_CLASSES])
def test_a_renamed_plugin_class_answers_to_its_old_name_with_a_warning(module, old, new):
    where = importlib.import_module(f"ncs_des.plugins.builtin.{module}")
    package = importlib.import_module("ncs_des.plugins.builtin")
    with pytest.warns(DeprecationWarning, match=f"{old} is now {new}"):
        assert getattr(where, old) is getattr(where, new)
    with pytest.warns(DeprecationWarning, match=f"{old} is now {new}"):
        assert getattr(package, old) is getattr(where, new)


def test_every_builtin_class_is_named_after_its_plugin():
    """The class name holds the plugin name's words (``zcs_bucket_brigade``: ``ZCSBucketBrigade``;
    ``ga``: ``GA`` or ``GeneticAlgorithm``), but for ``none`` (``NoConstructivism``)."""
    from ncs_des.plugins.builtin import BUILTINS

    loose = {"none"}  # NoConstructivism
    for cls in BUILTINS:
        squashed, name = cls.name.replace("_", ""), cls.__name__.lower()
        assert cls.name in loose or squashed in name or squashed.replace("ga", "geneticalgorithm") in name, cls
