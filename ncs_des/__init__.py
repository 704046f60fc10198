"""ncs-des: a discrete-event simulation framework for neural learning classifier
systems (Hurst & Bull's NCS and T-NCS).

The package, room by room: ``config`` (scenario files), ``kernel`` (the SimPy
trial loop), ``learner`` (the rule-base and the stages' caller), ``plugins``
(the hook contract and the built-in NCS), ``worlds`` (the world interface,
mazes, the robot arena), ``history`` (HDF5 writing and reading), ``analysis``
and ``plotting`` (reading histories back), ``runs`` (replicates, jobs,
output files) and ``cli`` (the ``ncs-des`` command).

The Python API for notebooks and scripts::

    import ncs_des
    loaded = ncs_des.load_scenario("scenarios/woods1.toml", ["run.runs=2", "run.trials=3000"])
    path = ncs_des.run(loaded, "woods1.h5", jobs=2)
    steps = ncs_des.analysis.trials(path, "steps")        # (runs, trials)
    print(ncs_des.analysis.format_summary(ncs_des.analysis.summary(path)))

and ``envs`` (the worlds as Gymnasium environments: ``gymnasium.make("ncs_des/Woods1-v0")``).
"""

from __future__ import annotations

from .version import __version__

__all__ = ["__version__", "analysis", "load_scenario", "run", "validate"]

from .envs import install as _install_envs  # noqa: E402 - cheap: Gymnasium is imported only when it registers

_install_envs()  # the worlds as Gymnasium environments, once Gymnasium is imported (ncs_des.envs)


def load_scenario(path, overrides=()):
    """Read and validate a scenario file; ``overrides`` are ``"KEY=VALUE"``
    strings as for ``--set``.  Returns a :class:`ncs_des.config.loading.Loaded`
    (``.config`` is the validated scenario).  Bad input raises
    :class:`ncs_des.errors.ScenarioError` with a one-line message."""
    from .config.loading import load

    return load(path, list(overrides))


def validate(loaded) -> None:
    """Everything ``ncs-des validate`` checks beyond loading (the world, every change, the memory,
    and the history's size against the free disk of the current folder)."""
    from pathlib import Path

    from .runs.runner import validate as check

    check(loaded, folder=Path.cwd())


def run(loaded, out, force: bool = False, jobs: int = 1, progress=None, resume: bool = False):
    """Run every replicate of a loaded scenario into history file ``out`` (as
    ``ncs-des run``); returns its path.

    - ``loaded``: what :func:`load_scenario` returns;
    - ``out``: the history file to write (a ``str`` or path);
    - ``force``: replace an existing ``out`` (and discard a partial history ncs-des wrote);
    - ``jobs``: replicates run at once, in worker processes (a whole number, 1 or more);
    - ``progress``: None or False (nothing), True (a progress bar on stderr), or a
      callable ``progress(n)`` given counts of finished trials;
    - ``resume``: continue the partial history a stopped or killed run left
      (refused when there is nothing to resume).

    Bad arguments and refused outputs raise :class:`ncs_des.errors.NcsError`
    (an ``OutputError`` for the output), a signal
    :class:`ncs_des.runs.signals.Interrupted`; their messages name these
    parameters (``resume=True``), not the command line's flags."""
    from .errors import NcsError

    try:
        return _run(loaded, out, force, jobs, progress, resume)
    except NcsError as exc:
        exc.args = (_pythonic(str(exc)),)
        raise


def _run(loaded, out, force, jobs, progress, resume):
    import os

    from .config.loading import Loaded
    from .errors import NcsError
    from .runs.runner import run_scenario

    if not isinstance(loaded, Loaded):
        raise NcsError(f"ncs_des.run: loaded: expected what ncs_des.load_scenario returns, got {type(loaded).__name__}")
    if not isinstance(out, (str, os.PathLike)) or not str(out).strip():
        raise NcsError(f"ncs_des.run: out: expected a history file name (a str or a path), got {out!r}")
    for name, value in (("force", force), ("resume", resume)):
        if not isinstance(value, bool):
            raise NcsError(f"ncs_des.run: {name}: expected True or False, got {value!r}")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise NcsError(f"ncs_des.run: jobs: expected a whole number, 1 or more, got {jobs!r}")
    if progress is not None and not isinstance(progress, bool) and not callable(progress):
        raise NcsError(f"ncs_des.run: progress: expected None, True, False or a callable progress(n), got {progress!r}")
    if progress is True:
        import sys

        from tqdm import tqdm

        cfg = loaded.config
        with tqdm(total=cfg.run.runs * cfg.run.trials, unit="trial", file=sys.stderr) as bar:
            return run_scenario(loaded, out, force=force, jobs=jobs, progress=bar.update, resume=resume)
    return run_scenario(loaded, out, force=force, jobs=jobs, progress=progress or None, resume=resume)


#: the command line's words in a message, as :func:`run`'s parameters
_PYTHON_WORDS = (("--force", "force=True"), ("--resume", "resume=True"), ("--jobs", "jobs"),
                 ("--set values", "overrides"),
                 ("--set", "overrides"), ("another -o", "another out"), ("with -o", "with out"),
                 ("-o:", "out:"))  # fmt: skip


def _pythonic(message: str) -> str:
    for word, python in _PYTHON_WORDS:
        message = message.replace(word, python)
    return message


def __getattr__(name):
    if name == "analysis":  # imported on first use: it pulls in h5py
        import importlib

        return importlib.import_module(".analysis", __name__)
    raise AttributeError(f"module 'ncs_des' has no attribute {name!r}")
