"""Where one Woods1 step goes: cProfile of the bench's run (Woods1, P = 1000, GA on), after a
warm-up run that loads the compiled kernels, with each function's own time summed by part of
ncs-des (the kernel's trial loop and SimPy, the world, the learner's glue, the compiled step,
the match cache and the forward passes it asks for, the records), then the 25 functions of most
own time.  Shares, not absolute times: cProfile adds a constant per Python call, so the parts
made of many small calls look larger than they are.

Usage: .venv/bin/python reproduce/bench/step_profile.py [--trials N] > reproduce/bench/step-profile.txt
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats

from ncs_des.runs.bench import woods1
from ncs_des.runs.build import execute

#: part -> path fragments of the functions whose own time it sums (first match wins)
PARTS = (
    ("the compiled moves (ncs_des/compiled/moves.py: whole trials)", ("ncs_des/compiled/moves.py",)),
    ("compiled step and kernels (ncs_des/compiled)", ("ncs_des/compiled/",)),
    ("forward passes and matching (mlp, matching)", ("builtin/mlp.py", "builtin/matching.py")),
    ("match cache (learner/matchcache.py)", ("learner/matchcache.py",)),
    ("learner glue (learner.py, rulebase.py, births)", ("learner/", "rulebase.py")),
    ("other built-in stages (covering ...)", ("plugins/",)),
    ("the trial loop (kernel/)", ("ncs_des/kernel/",)),
    ("SimPy", ("simpy/",)),
    ("the world (worlds/grid)", ("worlds/",)),
    ("records and history (runs/, history/)", ("ncs_des/runs/", "ncs_des/history/")),
    ("numpy (its calls and methods)", ("numpy",)),
)


def part_of(path: str) -> str:
    for name, fragments in PARTS:
        if any(f in path for f in fragments):
            return name
    return "other (Python built-ins, numba dispatch)"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trials", type=int, default=4000, help="trials of the profiled run (default 4000)")
    trials = ap.parse_args().trials
    execute(woods1(50, 1000, 1), 0, [])  # loads (or compiles) every kernel first
    loaded = woods1(trials, 1000, 1)
    prof = cProfile.Profile()
    prof.enable()
    _, learner, _ = execute(loaded, 0, [])
    prof.disable()
    stats = pstats.Stats(prof)
    total = sum(row[2] for row in stats.stats.values())  # type: ignore[attr-defined]
    shares: dict[str, float] = {}
    for (path, _line, name), row in stats.stats.items():  # type: ignore[attr-defined]
        key = part_of(f"{path}:{name}")
        shares[key] = shares.get(key, 0.0) + row[2]
    print("# .venv/bin/python reproduce/bench/step_profile.py > reproduce/bench/step-profile.txt")
    print(f"# reproduce/bench/step-profile.txt: cProfile of the bench run (Woods1, P = 1000, {trials} trials, "
          f"GA on), {learner.step_count} steps, fused step {'on' if learner.fused is not None else 'off'}, "
          f"compiled moves {'on' if learner.mover() is not None else 'off'}; "
          f"own time by part, {total:.2f} s in all ({total / learner.step_count * 1e6:.1f} us a step under cProfile)")
    for key, value in sorted(shares.items(), key=lambda kv: -kv[1]):
        print(f"{value / total:6.1%}  {value / learner.step_count * 1e6:6.2f} us/step  {key}")
    out = io.StringIO()
    pstats.Stats(prof, stream=out).sort_stats("tottime").print_stats(25)
    print(out.getvalue())


if __name__ == "__main__":
    main()
