"""Where a CartPole step goes: cProfile of a short run of scenarios/cartpole.toml (after a warm-up run
that loads the compiled kernels), with the own time of the RBF pass, the cumulative time of
gymnasium's own step, and everything else, per step.  Shares under cProfile, which adds a constant
per Python call: the Python parts look larger than they are.

Usage: .venv/bin/python reproduce/bench/gym_profile.py [--trials N] > reproduce/bench/gym-profile.txt
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
from pathlib import Path

from ncs_des.config.loading import load
from ncs_des.runs.build import execute

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "cartpole.toml"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trials", type=int, default=60, help="trials of the profiled run (default 60)")
    trials = ap.parse_args().trials
    settings = [f"run.trials={trials}", "run.exploit_trials=0", "run.runs=1"]
    execute(load(SCENARIO, ["run.trials=2", "run.exploit_trials=0", "run.runs=1"]), 0, [])  # loads the kernels
    prof = cProfile.Profile()
    prof.enable()
    _, learner, _ = execute(load(SCENARIO, settings), 0, [])
    prof.disable()
    stats = pstats.Stats(prof)
    rows = stats.stats  # type: ignore[attr-defined]
    steps = learner.step_count
    total = sum(row[2] for row in rows.values())
    rbf = sum(row[2] for (path, _, name), row in rows.items() if path.endswith("compiled/forward.py") and name == "rbf")
    gym = sum(row[3] for (path, _, name), row in rows.items()
              if path.endswith("classic_control/cartpole.py") and name == "step")
    print("# .venv/bin/python reproduce/bench/gym_profile.py > reproduce/bench/gym-profile.txt")
    print(f"# reproduce/bench/gym-profile.txt: cProfile of scenarios/cartpole.toml, {trials} trials, {steps} steps; "
          f"{total / steps * 1e6:.1f} us a step under cProfile")
    print(f"{rbf / steps * 1e6:7.1f} us/step  the RBF pass over the rule-base (compiled/forward.py: rbf, own time)")
    print(f"{gym / steps * 1e6:7.1f} us/step  gymnasium's CartPole step (cumulative, its action check included)")
    print(f"{(total - rbf - gym) / steps * 1e6:7.1f} us/step  the rest: the per-decision Python and the other kernels")
    out = io.StringIO()
    pstats.Stats(prof, stream=out).sort_stats("tottime").print_stats(20)
    print(out.getvalue())


if __name__ == "__main__":
    main()
