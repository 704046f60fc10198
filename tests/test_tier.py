"""The test tiers: ``pytest -m "not slow"`` (the fast tier) leaves out what is slow.

Two checks keep the ``slow`` marks honest.  At run time (tests/conftest.py) a
test not marked slow that starts a learning run's process (``ncs-des run`` or
``sweep``, a run's worker) or a pip install fails, naming what it started.
Statically (here) a test that kills or signals a process, starts a Dask
cluster or installs with pip -- itself, or through a fixture or helper
function of its module -- is marked slow (itself or its module).
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from helpers import launches_slow_work

TESTS = Path(__file__).resolve().parent

#: the names whose use makes a test slow: kills and signals, clusters, pip installs
SLOW_NAMES = {"kill", "killpg", "LocalCluster", "pip_install", "send_signal", "terminate"}


@pytest.mark.parametrize(
    ("argv", "what"),
    [
        ([sys.executable, "-m", "ncs_des", "run", "s.toml"], "an `ncs-des run` process"),
        ([sys.executable, "-m", "ncs_des", "sweep", "study.toml", "-o", "out"], "an `ncs-des sweep` process"),
        (["/venv/bin/ncs-des", "--debug", "run", "s.toml"], "an `ncs-des run` process"),
        ([sys.executable, "-P", "-m", "ncs_des.runs.worker", "{}"], "a run's worker process"),
        ([sys.executable, "-m", "pip", "install", "--target", "t", "src"], "a pip install"),
        ("ncs-des run s.toml", "an `ncs-des run` process"),
        ([sys.executable, "-m", "ncs_des", "summary", "run"], None),  # a history named "run" is no run
        ([sys.executable, "-m", "ncs_des", "--help"], None),
        ([sys.executable, "-c", "pass"], None),
    ],
)
def test_what_counts_as_slow_work(argv, what):
    assert launches_slow_work(argv) == what


def test_a_fast_test_that_starts_a_run_process_fails_before_it_starts(tmp_path):
    with pytest.raises(AssertionError, match=r"starts an `ncs-des run` process .* but is not marked slow"):
        subprocess.run([sys.executable, "-m", "ncs_des", "run", "nothere.toml"], cwd=tmp_path, capture_output=True)
    with pytest.raises(AssertionError, match=r"starts a run's worker process"):
        subprocess.Popen([sys.executable, "-P", "-m", "ncs_des.runs.worker", "{}"], cwd=tmp_path)


def test_a_fast_test_may_start_other_processes(tmp_path):
    proc = subprocess.run([sys.executable, "-c", "print('ok')"], cwd=tmp_path, capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stdout == "ok\n"


@pytest.mark.slow
def test_a_slow_test_may_start_a_run_process(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "ncs_des", "run", "nothere.toml", "-o", "o.h5"], cwd=tmp_path,
                          capture_output=True, text=True)  # fmt: skip
    assert proc.returncode == 2 and "nothere.toml" in proc.stderr, proc.stderr


# ------------------------------------------------------------- static check
def _is_slow_mark(node: ast.expr) -> bool:
    """``pytest.mark.slow`` (or a list/tuple holding it)."""
    if isinstance(node, (ast.List, ast.Tuple)):
        return any(_is_slow_mark(e) for e in node.elts)
    return isinstance(node, ast.Attribute) and node.attr == "slow"


def _used_names(node: ast.AST) -> set[str]:
    names = set()
    for sub in ast.walk(node):
        if isinstance(sub, ast.Name):
            names.add(sub.id)
        elif isinstance(sub, ast.Attribute):
            names.add(sub.attr)
    return names


def unmarked_slow_tests(source: str) -> list[tuple[str, str]]:
    """``(test, name)`` for each test function of the module ``source`` that
    uses one of :data:`SLOW_NAMES` -- in its body, or in a function of the
    module (a fixture, a helper) it names, however deep -- and is not marked
    slow, nor its module."""
    tree = ast.parse(source)
    for node in tree.body:
        if (
            isinstance(node, ast.Assign)
            and any(isinstance(t, ast.Name) and t.id == "pytestmark" for t in node.targets)
            and _is_slow_mark(node.value)
        ):
            return []
    functions = {n.name: n for n in tree.body if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))}
    direct = {name: _used_names(f) | {a.arg for a in f.args.args} for name, f in functions.items()}

    def slow_names(name, seen) -> set[str]:
        seen.add(name)
        found = direct[name] & SLOW_NAMES
        for other in (direct[name] & set(functions)) - seen:
            found |= slow_names(other, seen)
        return found

    out = []
    for name, f in functions.items():
        if not name.startswith("test") or any(_is_slow_mark(d) for d in f.decorator_list):
            continue
        found = slow_names(name, set())
        if found:
            out.append((name, sorted(found)[0]))
    return out


def test_the_static_check_finds_a_kill_through_a_fixture():
    source = (
        "import os, pytest\n"
        "@pytest.fixture\ndef victim():\n    os.killpg(1, 9)\n"
        "def helper():\n    return victim\n"
        "def test_a(victim):\n    pass\n"
        "def test_b():\n    helper()\n"
        "@pytest.mark.slow\ndef test_c(victim):\n    pass\n"
        "def test_d():\n    pass\n"
    )
    assert unmarked_slow_tests(source) == [("test_a", "killpg"), ("test_b", "killpg")]
    assert unmarked_slow_tests("import pytest\npytestmark = pytest.mark.slow\n" + source) == []


@pytest.mark.parametrize("path", sorted(TESTS.glob("test_*.py")), ids=lambda p: p.name)
def test_every_test_that_kills_clusters_or_installs_is_marked_slow(path):
    assert unmarked_slow_tests(path.read_text(encoding="utf-8")) == [], (
        f"{path.name}: mark these @pytest.mark.slow (they kill or signal a process, start a cluster or pip install)"
    )


# ------------------------------------------------- fast equivalents of slow tests
TINY_STUDY = """\
title = "tiny"
scenario = "{scenario}"
replicates = 2
[set]
"run.trials" = 6
"run.exploit_trials" = 2
"learner.population" = 20
[grid]
"learner.tau" = [0.05, 0.1]
"""


@pytest.mark.slow  # 3.5-7 s of CPU: the fast tier's heaviest (reproduce/checks/suite-times.txt)
def test_a_tiny_sweep_in_process_is_indexed_summarised_plotted_and_rerun_as_nothing(tmp_path):
    """What test_studies checks of a sweep with worker processes, in this
    process and small: the index, each point a history of its settings, the
    study's summary and its plot by a grid key, a rerun that runs nothing."""
    import csv

    import h5py

    from helpers import assert_usage_error, cli

    woods1 = TESTS.parent / "scenarios" / "woods1.toml"
    (tmp_path / "study.toml").write_text(TINY_STUDY.format(scenario=woods1), encoding="utf-8")
    proc = cli(tmp_path, "sweep", "study.toml", "-o", "out", "--no-progress")
    assert proc.returncode == 0, proc.stderr
    out = tmp_path / "out"
    rows = list(csv.reader((out / "index.csv").read_text().splitlines()))
    assert rows[0] == ["point", "learner.tau", "file", "replicates_done"]
    assert [r[:2] + r[3:] for r in rows[1:]] == [["0", "0.05", "2"], ["1", "0.1", "2"]]
    for point in (0, 1):
        with h5py.File(out / f"point-{point:03d}.h5", "r") as f:
            assert sorted(f["runs"]) == ["0", "1"] and f["runs/0/trials/steps"].shape == (6,)
    before = {p.name: p.stat().st_mtime_ns for p in out.glob("point-*.h5")}
    again = cli(tmp_path, "sweep", "study.toml", "-o", "out", "--no-progress")
    assert again.returncode == 0, again.stderr
    assert {p.name: p.stat().st_mtime_ns for p in out.glob("point-*.h5")} == before
    summary = cli(tmp_path, "summary", "out", "--csv")
    assert summary.returncode == 0, summary.stderr
    assert [(r["point"], r["replicates"]) for r in csv.DictReader(summary.stdout.splitlines())] == [
        ("0", "2"),
        ("1", "2"),
    ]
    plotted = cli(tmp_path, "plot", "out", "--by", "learner.tau", "-o", tmp_path / "figs")
    assert plotted.returncode == 0, plotted.stderr
    assert (tmp_path / "figs" / "by-learner.tau-0-steps.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    line = assert_usage_error(cli(tmp_path, "plot", "out", "--by", "learner.beta"))
    assert "not a grid key of the study (grid keys: learner.tau)" in line


def test_a_worker_runs_the_recorded_replicate_in_process_as_the_parent_would(tmp_path, capsys):
    """ncs_des.runs.worker (a process of its own in the slow tests): its
    ``main`` on a partial folder writes the replicate the parent would write,
    says its progress on stdout, and names a bad spec's error in one message."""
    import json
    import os

    from ncs_des.config.loading import load
    from ncs_des.history.assemble import pack
    from ncs_des.history.segments import write_root
    from ncs_des.runs import worker
    from ncs_des.runs.keeper import record_run

    from helpers import assert_identical

    scenario = TESTS.parent / "scenarios" / "woods1.toml"
    over = ["run.trials=5", "run.exploit_trials=1", "run.runs=1", "learner.population=20"]
    loaded = load(scenario, over)
    histories = []
    for name in ("parent", "worker"):
        partial = tmp_path / f"{name}.h5.partial"
        partial.mkdir()
        write_root(partial, loaded, 1)
        if name == "parent":
            assert record_run(loaded, 0, partial)
        else:
            spec = {"scenario": str(scenario), "overrides": over, "index": 0, "partial": str(partial),
                    "report": True, "parent": os.getppid()}  # fmt: skip
            assert worker.main(spec) == 0
            said = [line.split(" ", 1) for line in capsys.readouterr().out.splitlines()]
            assert said and {kind for kind, _ in said} == {"progress"} and json.loads(said[-1][1]) == 5, said
        histories.append(pack(partial, tmp_path / f"{name}.h5"))
    assert_identical(*histories)
    bad = {"scenario": str(scenario), "overrides": over, "index": 0, "partial": str(tmp_path / "none.h5.partial"),
           "report": False, "parent": os.getppid()}  # fmt: skip
    assert worker.main(bad) == 2
    kind, message = capsys.readouterr().out.strip().split(" ", 1)
    assert kind == "error" and "none.h5.partial" in json.loads(message), message


def test_a_dask_task_s_files_put_in_place_are_the_replicate_the_process_would_write(tmp_path):
    """ncs_des.studies.on_dask without a cluster: a task's files (the replicate
    run in a scratch folder), put into a partial folder, pack to the history
    that recording the replicate there gives."""
    from ncs_des.config.loading import load
    from ncs_des.history.assemble import pack
    from ncs_des.history.segments import write_root
    from ncs_des.runs.keeper import record_run
    from ncs_des.studies.on_dask import put_replicate, replicate_files

    from helpers import assert_identical

    loaded = load(TESTS.parent / "scenarios" / "woods1.toml", ["run.trials=4", "run.exploit_trials=1", "run.runs=2",
                                                              "learner.population=20"])  # fmt: skip
    histories = []
    for name in ("recorded", "tasks"):
        partial = tmp_path / f"{name}.h5.partial"
        partial.mkdir()
        write_root(partial, loaded, 2)
        for index in (0, 1):
            if name == "recorded":
                assert record_run(loaded, index, partial)
            else:
                files = replicate_files(loaded, index)
                assert files and all(isinstance(data, bytes) for data in files.values())
                put_replicate(partial, index, files)
        histories.append(pack(partial, tmp_path / f"{name}.h5"))
    assert_identical(*histories)


@pytest.mark.slow  # 3.5-7 s of CPU: the fast tier's heaviest (reproduce/checks/suite-times.txt)
def test_a_short_constructivism_run_gives_its_lineage_plots_and_rules_in_process(tmp_path):
    """What test_genealogy checks on two 300-trial runs of P = 1000, on one of
    30 trials of P = 60: ``plot --lineage`` draws the Muller plot and the
    ancestry tree, ``rules`` lists the fittest first."""
    from helpers import cli

    scenario = TESTS.parent / "scenarios" / "woods1-nonstationary-constructivism.toml"
    sets = ["run.trials=30", "run.exploit_trials=5", "run.runs=1", "learner.population=60", "record.snapshot_every=10",
            "changes.0.at_trial=15"]  # fmt: skip
    done = cli(tmp_path, "run", scenario, "-o", "m.h5", "--no-progress", *(x for s in sets for x in ("--set", s)))
    assert done.returncode == 0, done.stderr
    plotted = cli(tmp_path, "plot", "m.h5", "--lineage", "--run", "0", "--top", "4", "-o", tmp_path / "figs")
    assert plotted.returncode == 0, plotted.stderr
    for name in ("m-muller-run0.png", "m-ancestry-run0.png"):
        assert (tmp_path / "figs" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    rules = cli(tmp_path, "rules", "m.h5", "--top", "3")
    assert rules.returncode == 0, rules.stderr
    lines = rules.stdout.splitlines()
    assert "3 of 60 rules, fittest first" in lines[0] and lines[1].split()[:3] == ["id", "fitness", "mu"]
    fitness = [float(line.split()[1]) for line in lines[2:5]]
    assert fitness == sorted(fitness, reverse=True)
