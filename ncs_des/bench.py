"""Benchmark: environment steps per second, Woods1, P = 1000, GA on.

It times the real loop -- SimPy kernel, stage hooks, per-trial records -- with
no exploit phase, so the GA runs at ``ga_rate`` throughout.  It prints the
numbers rather than asserting them: speed is a measurement, not a test.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from .plugins.hookspecs import hookimpl
from .scenario import Loaded, Scenario


class _Count:
    name = "bench-count"

    def __init__(self):
        self.trials = 0

    @hookimpl
    def ncs_trial_end(self, learner, record):
        self.trials += 1


def woods1(trials: int, population: int, seed: int) -> Loaded:
    cfg = Scenario.model_validate(
        {
            "title": "bench",
            "world": {"kind": "grid", "map": "woods1"},
            "learner": {"population": population},
            "run": {"trials": trials, "exploit_trials": 0, "runs": 1, "seed": seed},
        }
    )
    return Loaded(cfg, Path("bench.toml"), "", [])


def time_run(loaded: Loaded):
    """(steps, seconds) of one run of ``loaded``, records built every trial."""
    from .runner import execute

    counter = _Count()
    t0 = time.perf_counter()
    _, learner, _ = execute(loaded, 0, [counter])
    return learner.step_count, time.perf_counter() - t0


def bench(trials: int = 4000, population: int = 1000, seed: int = 1, repeat: int = 3) -> float:
    loaded = woods1(trials, population, seed)
    print(f"ncs-des bench: Woods1, P={population}, GA on (p={loaded.config.learner.ga_rate}), "
          f"{trials} trials, best of {repeat}; pid {os.getpid()}, numpy {np.__version__}")
    best = 0.0
    for i in range(repeat):
        steps, secs = time_run(loaded)
        rate = steps / secs
        best = max(best, rate)
        print(f"  run {i + 1}: {steps} steps in {secs:.2f} s = {rate:,.0f} steps/s")
    print(f"best: {best:,.0f} environment steps per second (one core)")
    return best
