"""Where a steady Woods1 trial goes, by wall time of the calls the trial loop makes (no profiler):
the bench's run (Woods1, P = 1000, GA on, 5,000 trials), each call below wrapped in a timer, summed
over the trials after the first 1,000 and divided by their number; "other" is the rest of the
trial (the SimPy event, the loop itself, the observers).  Each wrapper adds about 0.3 us.

Usage: .venv/bin/python reproduce/bench/trial_parts.py > reproduce/bench/trial-parts.txt
"""

from __future__ import annotations

import argparse
import time

from ncs_des.kernel import trial as kernel_trial
from ncs_des.learner import moves as learner_moves
from ncs_des.plugins.hookspecs import hookimpl
from ncs_des.runs.bench import woods1
from ncs_des.runs.build import build_run, run_replicate
from ncs_des.worlds.grid.world import GridWorld

TRIALS, STEADY = 5000, 1000
spent: dict[str, float] = {}


def timed(owner, name: str, label: str) -> None:
    function = getattr(owner, name)

    def wrapper(*args, **kwargs):
        t = time.perf_counter()
        try:
            return function(*args, **kwargs)
        finally:
            spent[label] = spent.get(label, 0.0) + time.perf_counter() - t

    setattr(owner, name, wrapper)


class Mark:
    """Clears the sums when the rule-base's transient is over."""

    name = "mark"

    def __init__(self):
        self.trials, self.start, self.steps = 0, 0.0, 0

    @hookimpl
    def ncs_trial_end(self, learner, record):
        self.trials += 1
        if self.trials == STEADY:
            spent.clear()
            self.start, self.steps = time.perf_counter(), learner.step_count


def main() -> None:
    argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter).parse_args()
    timed(GridWorld, "reset", "the world's reset")
    timed(kernel_trial.Trial, "__init__", "the Trial and its TrialStats")
    timed(learner_moves.CompiledMoves, "moves", "the compiled moves (kernel, dispatch and glue)")
    timed(kernel_trial.Trial, "end", "the trial's end in the learner")
    timed(kernel_trial.TrialStats, "record", "the record (with the rule-base summary)")
    timed(kernel_trial, "frozen", "the record's read-only view")
    print("# .venv/bin/python reproduce/bench/trial_parts.py > reproduce/bench/trial-parts.txt")
    for attempt in (1, 2):
        mark = Mark()
        loaded = woods1(TRIALS, 1000, 1)
        replicate = build_run(loaded, 0, [mark])
        run_replicate(loaded, 0, replicate)
        seconds, n = time.perf_counter() - mark.start, TRIALS - STEADY
        steps = replicate.learner.step_count - mark.steps
        print(f"run {attempt}: {n} trials after the first {STEADY}, {steps / n:.2f} steps a trial, "
              f"{seconds / n * 1e6:.1f} us a trial ({steps / seconds:,.0f} steps/s)")
        for label, value in spent.items():
            print(f"  {value / n * 1e6:6.1f} us  {label}")
        other = (seconds - sum(spent.values())) / n * 1e6
        print(f"  {other:6.1f} us  other (the SimPy event, the loop, the observers)")


if __name__ == "__main__":
    main()
