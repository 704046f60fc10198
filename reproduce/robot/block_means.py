"""Mean time to goal per block of trials, over the runs of several histories, for groups side by side.

Usage: .venv/bin/python reproduce/robot/block_means.py [--block 10] NAME=H1.h5,H2.h5,... [NAME=...]

Each group's histories' runs are pooled; for each block of --block trials the
table gives the mean over runs of the block's mean time_to_goal (seconds) and,
in brackets, the standard deviation of the runs' block means. Runs over the
robot link (histories with ``overruns``) add a line per group: overruns and
stale samples per trial and as a share of the sensor samples. Prints to stdout.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np


def block_means(paths: list[str], block: int) -> np.ndarray:
    """``(runs, blocks)``: each run's mean time_to_goal over each block of ``block`` trials."""
    from ncs_des.history.reader import trials  # lazy: --help answers without importing h5py

    rows = np.vstack([trials(p, "time_to_goal") for p in paths])
    blocks = rows.shape[1] // block
    return np.nanmean(rows[:, : blocks * block].reshape(len(rows), blocks, block), axis=2)


def link_counts(paths: list[str]) -> str | None:
    """Overruns and stale samples of runs over the robot link, or None for runs without them."""
    from ncs_des.history.reader import trials  # lazy: --help answers without importing h5py

    try:
        counts = {name: np.concatenate([np.ravel(trials(p, name)) for p in paths])
                  for name in ("overruns", "stale_samples", "samples")}
    except Exception:  # noqa: BLE001 - a history of the arena has no link counts
        return None
    share = {name: 100 * counts[name].sum() / max(1, counts["samples"].sum()) for name in ("overruns", "stale_samples")}
    return (f"overruns per trial mean {counts['overruns'].mean():.2f} (max {int(counts['overruns'].max())}, "
            f"{share['overruns']:.2f}% of samples); stale samples per trial mean "
            f"{counts['stale_samples'].mean():.2f} ({share['stale_samples']:.2f}%)")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("groups", nargs="+", metavar="NAME=H1.h5,H2.h5", help="a group of histories")
    parser.add_argument("--block", type=int, default=10, help="trials per block (default 10)")
    args = parser.parse_args(argv)
    table, links = {}, {}
    for group in args.groups:
        name, _, paths = group.partition("=")
        table[name] = block_means(paths.split(","), args.block)
        links[name] = link_counts(paths.split(","))
    width = max(len(name) for name in table)
    blocks = min(t.shape[1] for t in table.values())
    head = " ".join(f"{f'{b * args.block}-{(b + 1) * args.block - 1}':>14}" for b in range(blocks))
    print(f"{'trials':<{width}} {head} {'all':>14}")
    for name, t in table.items():
        cells = " ".join(f"{t[:, b].mean():7.1f} ({t[:, b].std():4.1f})" for b in range(blocks))
        whole = t[:, :blocks].mean(axis=1)
        print(f"{name:<{width}} {cells} {whole.mean():7.1f} ({whole.std():4.1f})   runs: {len(t)}")
    for name, line in links.items():
        if line is not None:
            print(f"# {name}: {line}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
