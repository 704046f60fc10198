"""cProfile of one event-arena learner run (scenarios/phototaxis.toml, 40 trials, run 0): where the time goes.

Prints the 30 functions of most cumulative time, then the 25 of most own time.

Usage: .venv/bin/python reproduce/bench/arena_profile.py > reproduce/bench/arena-events-profile.txt
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats

from ncs_des.runs.bench import execute, load
from ncs_des.runs.validation import check


def main() -> None:
    loaded = load("scenarios/phototaxis.toml", ["run.trials=40", "run.runs=1"])
    check(loaded)
    prof = cProfile.Profile()
    prof.enable()
    world, learner, env = execute(loaded, 0)
    prof.disable()
    print(f"# reproduce/bench/arena-events-profile.txt: cProfile of execute() of scenarios/phototaxis.toml, 40 trials, "
          f"run 0, physics = events: {env.now * world.tick_seconds:,.0f} simulated s, {learner.step_count} actions")
    for key, n in (("cumulative", 30), ("tottime", 25)):
        out = io.StringIO()
        pstats.Stats(prof, stream=out).sort_stats(key).print_stats(n)
        print(out.getvalue())


if __name__ == "__main__":
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args()
    main()
