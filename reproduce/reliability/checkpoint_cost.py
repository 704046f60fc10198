"""What checkpoints cost: one replicate of a scenario recorded as `ncs-des run`
records it, with the time spent writing checkpoints (and segments) measured
around the calls, against the run's wall time.

Usage: python reproduce/reliability/checkpoint_cost.py SCENARIO.toml [--set KEY=VALUE ...]
Prints, per setting of the interval: checkpoints written, seconds in them,
the share of the run's time, and the cost of one checkpoint.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from ncs_des.config.loading import load
from ncs_des.history import segments as writer
from ncs_des.history.segments import write_root
from ncs_des.runs import checkpoint, keeper

SETTINGS = {
    "default (by time, every 30 s)": [],
    "every 1000 trials": ["record.checkpoint_every=1000"],
    "every 100 trials": ["record.checkpoint_every=100"],
}


def timed(module, name, spent):
    original = getattr(module, name)

    def wrapper(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            spent.append(time.perf_counter() - t0)

    setattr(module, name, wrapper)
    return original


def measure(path, overrides):
    loaded = load(path, [*overrides, "run.runs=1"])
    saves, flushes = [], []
    original_save = timed(checkpoint, "save", saves)
    original_flush = writer.RunWriter.flush

    def flush(self):
        t0 = time.perf_counter()
        original_flush(self)
        flushes.append(time.perf_counter() - t0)

    writer.RunWriter.flush = flush
    try:
        with tempfile.TemporaryDirectory() as folder:
            partial = Path(folder) / "x.h5.partial"
            partial.mkdir()
            write_root(partial, loaded, 1)
            t0 = time.perf_counter()
            keeper.record_run(loaded, 0, partial)
            wall = time.perf_counter() - t0
    finally:
        checkpoint.save = original_save
        writer.RunWriter.flush = original_flush
    return wall, saves, flushes


def main(argv):
    path, extra = argv[0], [a.split("=", 1)[1] if a.startswith("--set=") else a for a in argv[1:] if a != "--set"]
    print(f"checkpoint cost: {path} {' '.join(extra)}, one run, this machine")
    for label, overrides in SETTINGS.items():
        wall, saves, flushes = measure(path, [*extra, *overrides])
        per = f"{1000 * sum(saves) / len(saves):.1f} ms each" if saves else "none written"
        print(f"  {label:32s} run {wall:6.2f} s; {len(saves):3d} checkpoints, {sum(saves):.3f} s "
              f"= {100 * sum(saves) / wall:.2f}% ({per}); {len(flushes)} segments, {100 * sum(flushes) / wall:.2f}%")


if __name__ == "__main__":
    if {"-h", "--help"} & set(sys.argv[1:]):  # the rest of the line is main's: SCENARIO [--set KEY=VALUE ...]
        ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
        ap.add_argument("scenario", metavar="SCENARIO.toml")
        ap.add_argument("--set", action="append", metavar="KEY=VALUE", help="a scenario override, as ncs-des run's")
        ap.parse_args()
    main(sys.argv[1:])
