"""Helpers shared by the tests."""

import contextlib
import io
import os
import re
import subprocess
import sys
import warnings
from pathlib import Path

import h5py
import numpy as np

from ncs_des.plugins.hookspecs import hookimpl


def cli(cwd, *args, timeout=180, path=None, process=False):
    """Run ``ncs-des ARGS`` in ``cwd``; return a :class:`subprocess.CompletedProcess`
    (``returncode``, ``stdout``, ``stderr``).

    In this process (:func:`in_process`) unless ``process`` is true or ``path``
    is given: a real ``python -m ncs_des`` is for tests of what only a process
    shows (a signal, a kill, a fresh interpreter, its environment).
    ``path``: a folder of installed packages to put first on ``PYTHONPATH``."""
    if not process and path is None:
        return in_process(cwd, *args)
    env = None
    if path is not None:
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(path), *filter(None, [os.environ.get("PYTHONPATH")])])}
    return subprocess.run(
        [sys.executable, "-m", "ncs_des", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=timeout,
        env=env,
    )


def _python_warning_filters() -> None:
    """The warning filters of a plain ``python`` (not pytest's), so that what a
    user would see on stderr is what is captured."""
    warnings.resetwarnings()
    warnings.filterwarnings("default", category=DeprecationWarning, module="__main__")
    for category in (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning):
        warnings.filterwarnings("ignore", category=category, append=True)


def _show_warning(message, category, filename, lineno, file=None, line=None):
    sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))


def in_process(cwd, *args):
    """``ncs-des ARGS`` as :func:`ncs_des.cli.main.main` in this process, in
    folder ``cwd``: what a process would return (status, stdout, stderr), without
    the second or so that starting one costs. Warnings go to stderr as in a
    plain interpreter; ``NCS_DES_DEBUG`` is restored after."""
    from ncs_des.cli.main import main

    argv = [str(a) for a in args]
    out, err = io.StringIO(), io.StringIO()
    debug = os.environ.get("NCS_DES_DEBUG")
    try:
        with (
            contextlib.chdir(cwd),
            warnings.catch_warnings(),
            contextlib.redirect_stdout(out),
            contextlib.redirect_stderr(err),
        ):
            _python_warning_filters()
            warnings.showwarning = _show_warning
            try:
                status = main(argv)
            except SystemExit as exc:  # argparse: --help, a usage error
                status = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
                if isinstance(exc.code, str):
                    err.write(exc.code + "\n")
    finally:
        if debug is None:
            os.environ.pop("NCS_DES_DEBUG", None)
        else:
            os.environ["NCS_DES_DEBUG"] = debug
    return subprocess.CompletedProcess(["ncs-des", *argv], status, out.getvalue(), err.getvalue())


def pip_install(source, target) -> None:
    """Build and install the package in folder ``source`` into folder ``target``
    with pip, offline (the build uses this environment's setuptools)."""
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation", "--no-index",
         "--disable-pip-version-check", "--target", str(target), str(source)],
        check=True, capture_output=True, text=True,
    )  # fmt: skip


def write_package(root, dist, modules: dict, entry_points: dict) -> None:
    """A package source folder: ``pyproject.toml`` naming ``dist`` 0.1 with
    ``entry_points`` (``{group: {name: "module:object"}}``), and ``modules``."""
    root.mkdir(parents=True)
    lines = ["[build-system]", 'requires = ["setuptools>=70.1"]', 'build-backend = "setuptools.build_meta"', "",
             "[project]", f'name = "{dist}"', 'version = "0.1"', ""]  # fmt: skip
    for group, points in entry_points.items():
        lines.append(f'[project.entry-points."{group}"]')
        lines += [f'{name} = "{target}"' for name, target in points.items()] + [""]
    lines += ["[tool.setuptools]", f"py-modules = {sorted(modules)!r}".replace("'", '"')]
    (root / "pyproject.toml").write_text("\n".join(lines) + "\n", encoding="utf-8")
    for module, source in modules.items():
        (root / f"{module}.py").write_text(source, encoding="utf-8")


def substitute(text, pattern, repl):
    """Replace the one line matching ``pattern``; fail if the template changed."""
    new, n = re.subn(pattern, repl, text, count=1, flags=re.M)
    assert n == 1, f"scenario template changed: {pattern!r} not found"
    return new


def assert_usage_error(proc):
    """A refused command: exit 2, one ``ncs-des: error:`` line, no traceback, no stdout."""
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("ncs-des: error: "), proc.stderr
    assert proc.stdout == "", proc.stdout
    return lines[0]


def make(cls, **params):
    """A plugin instance as a run makes it: ``cls(cls.Params(**params))``, or ``cls()``."""
    return cls(cls.Params(**params)) if cls.Params is not None else cls()


def listing(path):
    return sorted(p.name for p in Path(path).iterdir())


def run_bad(tmp_path, scen_name, *extra, out="out.h5"):
    """Run a scenario expected to be refused; check everything common to bad
    input (one line, status 2, no traceback, no file made); return the line."""
    before = listing(tmp_path)
    proc = cli(tmp_path, "run", scen_name, "-o", out, "--no-progress", *extra)
    line = assert_usage_error(proc)
    out_path = tmp_path / out if not os.path.isabs(out) else Path(out)
    assert not out_path.exists()
    assert not Path(str(out_path) + ".partial").exists()
    assert listing(tmp_path) == before, "files were created by a refused run"
    return line


def datasets(path: Path) -> dict:
    """Every per-run dataset of a history, by path."""
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(
            lambda name, obj: (
                out.__setitem__(name, obj[()]) if isinstance(obj, h5py.Dataset) and name.startswith("runs/") else None
            )
        )
    return out


def assert_identical(a: Path, b: Path) -> None:
    """Two histories hold the same per-run datasets, bit for bit (dtype, shape, bytes)."""
    da, db = datasets(a), datasets(b)
    assert sorted(da) == sorted(db)
    different = [
        k for k in da if da[k].dtype != db[k].dtype or da[k].shape != db[k].shape or da[k].tobytes() != db[k].tobytes()
    ]
    assert different == []


#: what a test not marked ``slow`` may not start: a process of a learning run or
#: sweep (``ncs-des run``/``sweep``, a run's worker) or a pip install
RUN_COMMANDS = ("run", "sweep", "tune")


def _command(words) -> str | None:
    """The first word that is not an option: a command line's command."""
    return next((w for w in words if not w.startswith("-")), None)


def launches_slow_work(argv) -> str | None:
    """What is slow about starting the process ``argv`` (None: nothing): an
    ``ncs-des run``/``sweep`` process, a run's worker (a module of ncs_des
    named ``*worker*``), or a pip install."""
    words = [
        os.fsdecode(a) if isinstance(a, bytes) else str(a) for a in ([argv] if isinstance(argv, (str, bytes)) else argv)
    ]
    if len(words) == 1:
        words = words[0].split()
    if not words:
        return None
    if "-m" in words[:-1]:
        at = words.index("-m")
        module, rest = words[at + 1], words[at + 2 :]
    else:
        module, rest = Path(words[0]).name, words[1:]
    if module.startswith("ncs_des") and "worker" in module:
        return "a run's worker process"
    if module in ("ncs_des", "ncs_des.cli", "ncs-des") and _command(rest) in RUN_COMMANDS:
        return f"an `ncs-des {_command(rest)}` process"
    if module.startswith("pip") and _command(rest) == "install":
        return "a pip install"
    return None


class InertAgent:
    """The do-nothing rest of a kernel agent (``Agent``) for tests whose agents only decide:
    every action kept at every sample, nothing learnt, no trial fields.  A subclass gives ``decide``."""

    covers = ga_events = 0

    def continue_action(self, ctx, x):
        return True

    def learn(self, ctx, outcome):
        pass

    def end_trial(self, ctx):
        pass

    def trial_fields(self):
        return {}


class Records:
    """An ``ncs_trial_end`` observer keeping every trial's record, its arrays copied."""

    name = "records"

    def __init__(self):
        self.rows = []

    @hookimpl
    def ncs_trial_end(self, learner, record):
        self.rows.append({k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in record.items()})
