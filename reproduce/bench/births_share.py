"""The birth log's share of a run's time, measured inside one run (so other load on the machine
scales the part and the whole alike, unlike two whole runs compared).

Usage: .venv/bin/python reproduce/bench/births_share.py SCENARIO [--set KEY=VALUE ...]

Runs the scenario's run 0 with the birth log on (``ncs-des run --runs 1``'s code path), timing
the log's own work where it happens: the learner's copies for each write (``Learner._write``
less ``Population.put``), ``BirthLog.add`` and ``BirthLog.drain``, and writing the drained rows
into each segment (``write_arrays`` of a segment, less the same call without them, by
writing each segment twice).  Then packs the partial history with and without its births
group, five times each, alternating, and takes the fastest of each.  Prints each part in
seconds and their sum as a share of the run.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ncs_des.config.loading import load
from ncs_des.history import assemble, atomic
from ncs_des.history import segments as writer
from ncs_des.learner import births as births_module
from ncs_des.learner.learner import Learner
from ncs_des.rulebase import Population
from ncs_des.runs.keeper import record_run

spent = {"write copies": 0.0, "add": 0.0, "drain": 0.0, "segment bytes": 0.0}
twice = [0.0]  # the extra writes of the segments without their births, taken off the run's time


def is_birth(key: str) -> bool:
    """A segment's births: one structured array, ``births`` (``births/<field>`` before 2026-12-17)."""
    return key == "births" or key.startswith("births/")


def timed(key, fn):
    def wrapper(*args, **kwargs):
        t = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            spent[key] += time.perf_counter() - t

    return wrapper


def main(scenario: str, overrides: list[str]) -> None:
    loaded = load(scenario, overrides + ["run.runs=1", "record.births=true"])
    put = Population.put
    put_time = [0.0]

    def timed_put(self, *args, **kwargs):
        t = time.perf_counter()
        put(self, *args, **kwargs)
        put_time[0] += time.perf_counter() - t

    write = Learner._write
    Population.put = timed_put
    Learner._write = timed("write copies", write)  # less put, below; less add, which it calls
    births_module.BirthLog.add = timed("add", births_module.BirthLog.add)
    births_module.BirthLog.drain = timed("drain", births_module.BirthLog.drain)

    write_arrays = atomic.write_arrays

    def segment_twice(path, arrays):
        kept = {k: v for k, v in arrays.items() if not is_birth(k)}
        if len(kept) < len(arrays):
            t0 = time.perf_counter()
            write_arrays(path, kept)
            t1 = time.perf_counter()
            write_arrays(path, arrays)
            spent["segment bytes"] += (time.perf_counter() - t1) - (t1 - t0)
            twice[0] += t1 - t0
        else:
            write_arrays(path, arrays)

    writer.write_arrays = segment_twice
    folder = Path(tempfile.mkdtemp())
    partial = folder / "out.h5.partial"
    partial.mkdir()
    writer.write_root(partial, loaded, 1)
    t = time.perf_counter()
    record_run(loaded, 0, partial)
    run = time.perf_counter() - t - twice[0]
    spent["write copies"] -= put_time[0] + spent["add"]

    bare = folder / "bare.h5.partial"
    shutil.copytree(partial, bare)
    for seg in (bare / "runs" / "0").glob("seg-*.npz"):
        arrays = dict(np.load(seg))
        write_arrays(seg, {k: v for k, v in arrays.items() if not is_birth(k)})
    packs = {"with": [], "without": []}
    for _ in range(5):
        for name, source in (("with", partial), ("without", bare)):
            t = time.perf_counter()
            assemble.pack(source, folder / f"{name}.h5")
            packs[name].append(time.perf_counter() - t)
    spent["packing"] = min(packs["with"]) - min(packs["without"])
    total = sum(spent.values())
    for key, value in spent.items():
        print(f"{key:>14}: {value:8.3f} s")
    print(f"{'the log':>14}: {total:8.3f} s of a {run:.2f} s run (packing "
          f"{min(packs['with']):.2f} s): {total / run:.2%}")
    shutil.rmtree(folder)


if __name__ == "__main__":
    if {"-h", "--help"} & set(sys.argv[1:]):  # the rest of the line is read as before: SCENARIO [--set KEY=VALUE ...]
        ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
        ap.add_argument("scenario", metavar="SCENARIO.toml")
        ap.add_argument("--set", action="append", metavar="KEY=VALUE", help="a scenario override, as ncs-des run's")
        ap.parse_args()
    args = sys.argv[1:]
    sets = [args[i + 1] for i, a in enumerate(args) if a == "--set"]
    main(args[0], sets)
