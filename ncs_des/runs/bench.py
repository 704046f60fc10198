"""Benchmarks: environment steps per second (Woods1, P = 1000, GA on), and
simulated seconds per wall-clock second (a robot-arena scenario).

They time the real loop -- SimPy kernel, stage hooks, per-trial records --
with no exploit phase, so the GA runs at ``ga_rate`` throughout.  They print
the numbers rather than asserting them: speed is a measurement, not a test.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
from pydantic import ValidationError

from ..config.loading import Loaded, apply_overrides, load, with_set
from ..config.messages import format_validation
from ..config.scenario import validate_scenario
from ..errors import ScenarioError
from ..plugins.hookspecs import hookimpl
from .build import execute
from .validation import check

#: trials after which the rule-base has left its initial transient (random
#: MLP rules match 8 inputs in 9, so [M] starts near 900 rules and shrinks to
#: ~150 over the first thousand trials, and a step costs more while it is large)
TRANSIENT = 1000


class _Clock:
    """Observer noting the time and step count when the transient ends."""

    name = "bench-clock"

    def __init__(self):
        self.trials = 0
        self.mark = None
        self.cpu_mark = None

    @hookimpl
    def ncs_trial_end(self, learner, record):
        self.trials += 1
        if self.trials == TRANSIENT:
            self.mark = (time.perf_counter(), learner.step_count)
            self.cpu_mark = time.process_time()


def woods1(trials: int, population: int, seed: int, overrides=()) -> Loaded:
    """The benchmark's scenario, ``overrides`` (``--set KEY=VALUE``) applied
    after the options; a value it refuses is a :class:`ScenarioError` naming
    the option, or the keys ``--set`` gave."""
    options = {"learner.population": "--population", "run.trials": "--trials", "run.seed": "--seed"}
    data = {
        "title": "bench",
        "world": {"kind": "grid", "map": "woods1"},
        "learner": {"population": population},
        "run": {"trials": trials, "exploit_trials": 0, "runs": 1, "seed": seed},
    }
    keys = apply_overrides(data, overrides, "the bench scenario")
    try:
        cfg = validate_scenario(data)
    except ValidationError as exc:
        key = ".".join(str(p) for p in exc.errors()[0]["loc"])
        source = f"bench {options[key]}" if key in options and key not in keys else "bench" + with_set(keys)
        raise ScenarioError(format_validation(exc, source)) from None
    return Loaded(cfg, Path("bench.toml"), "", list(overrides))


def _set(overrides) -> str:
    return "".join(f", --set {item}" for item in overrides)


def time_run(loaded: Loaded):
    """``(steps, seconds, steady_rate, steady_cpu_rate)`` of one run of ``loaded``
    (records built every trial); the steady rates are steps per second of wall
    time and of this process's CPU time after the first TRANSIENT trials (the
    CPU figure is the one to compare on a shared machine)."""
    clock = _Clock()
    t0 = time.perf_counter()
    _, learner, _ = execute(loaded, 0, [clock])
    t1, c1 = time.perf_counter(), time.process_time()
    steady = steady_cpu = float("nan")
    if clock.mark is not None and clock.cpu_mark is not None and learner.step_count > clock.mark[1]:
        steady = (learner.step_count - clock.mark[1]) / (t1 - clock.mark[0])
        steady_cpu = (learner.step_count - clock.mark[1]) / max(c1 - clock.cpu_mark, 1e-9)
    return learner.step_count, t1 - t0, steady, steady_cpu


def bench(trials: int = 4000, population: int = 1000, seed: int = 1, repeat: int = 3, overrides=()) -> float:
    """Print each run's steps per second, whole run and after the first :data:`TRANSIENT`
    trials (that figure only when the run is longer than the transient), and the best; return
    the best whole-run rate.  ``overrides``: ``--set KEY=VALUE`` on the benchmark's scenario
    (:func:`woods1`), checked as ``ncs-des run`` checks a scenario before it is timed, and
    named in the first line."""
    if repeat < 1:
        raise ScenarioError(f"bench --repeat: expected a whole number >= 1, got {repeat}")
    loaded = woods1(trials, population, seed, overrides)
    check(loaded)
    cfg = loaded.config
    print(f"ncs-des bench: Woods1, P={cfg.learner.population}, GA on (p={cfg.learner.ga_rate}), "
          f"{cfg.run.trials} trials, best of {repeat}{_set(overrides)}; pid {os.getpid()}, numpy {np.__version__}")
    trials = cfg.run.trials
    steady_too = trials > TRANSIENT
    best = 0.0
    steadies, cpus = [], []
    for i in range(repeat):
        steps, secs, steady, cpu = time_run(loaded)
        rate = steps / secs
        best = max(best, rate)
        steadies.append(steady)
        cpus.append(cpu)
        after = f"; after trial {TRANSIENT}: {steady:,.0f} steps/s" if steady_too and np.isfinite(steady) else ""
        after += f" ({cpu:,.0f} per CPU-second)" if steady_too and np.isfinite(cpu) else ""
        print(f"  run {i + 1}: {steps} steps in {secs:.2f} s = {rate:,.0f} steps/s{after}")
    print(f"best: {best:,.0f} environment steps per second (one core), whole run")
    finite = [v for v in steadies if np.isfinite(v)]
    if steady_too and finite:
        print(f"best: {max(finite):,.0f} environment steps per second (one core), after the first {TRANSIENT} trials")
        print(f"best: {max(v for v in cpus if np.isfinite(v)):,.0f} environment steps per CPU-second, "
              f"after the first {TRANSIENT} trials")
    else:
        print(f"(no figure after the first {TRANSIENT} trials, the rule-base's transient: the run has {trials}; "
              f"--trials above {TRANSIENT} gives one)")
    return best


def bench_arena(path, trials: int, repeat: int = 3, overrides=()) -> float:
    """Best simulated-to-wall-clock ratio of one run of an arena scenario, one core;
    ``overrides``: ``--set KEY=VALUE`` on it, after ``trials``, checked as in :func:`bench`."""
    if repeat < 1:
        raise ScenarioError(f"bench --repeat: expected a whole number >= 1, got {repeat}")
    loaded = load(path, [f"run.trials={trials}", "run.runs=1", *overrides])
    check(loaded)
    print(f"ncs-des bench: {path}, {loaded.config.run.trials} trials, one run, best of {repeat}{_set(overrides)}; "
          f"pid {os.getpid()}")
    best = 0.0
    for i in range(repeat):
        t0 = time.perf_counter()
        world, learner, env = execute(loaded, 0)
        secs = time.perf_counter() - t0
        simulated = env.now * world.tick_seconds
        best = max(best, simulated / secs)
        print(f"  run {i + 1}: {simulated:,.0f} simulated s in {secs:.2f} s = {simulated / secs:,.0f}x real time "
              f"({learner.step_count} actions, {learner.cache.misses} forward passes over the rule-base)")
    print(f"best: {best:,.0f} simulated seconds per wall-clock second (one core)")
    return best
