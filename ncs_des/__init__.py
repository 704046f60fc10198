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

__version__ = "0.2.0"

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
    """Run every replicate of a loaded scenario into history file ``out``
    (as ``ncs-des run``; ``resume=True`` as ``--resume``); returns its path."""
    from .runs.runner import run_scenario

    return run_scenario(loaded, out, force=force, jobs=jobs, progress=progress, resume=resume)


def __getattr__(name):
    if name == "analysis":  # imported on first use: it pulls in h5py
        import importlib

        return importlib.import_module(".analysis", __name__)
    raise AttributeError(f"module 'ncs_des' has no attribute {name!r}")
