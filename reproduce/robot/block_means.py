"""Mean time to goal per block of trials, over the runs of several histories, for groups side by side.

Usage: .venv/bin/python reproduce/robot/block_means.py [--block 10] NAME=H1.h5,H2.h5,... [NAME=...]

Each group's histories' runs are pooled; for each block of --block trials the
table gives the mean over runs of the block's mean time_to_goal (seconds) and,
in brackets, the standard deviation of the runs' block means. Prints to stdout.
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


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("groups", nargs="+", metavar="NAME=H1.h5,H2.h5", help="a group of histories")
    parser.add_argument("--block", type=int, default=10, help="trials per block (default 10)")
    args = parser.parse_args(argv)
    table = {}
    for group in args.groups:
        name, _, paths = group.partition("=")
        table[name] = block_means(paths.split(","), args.block)
    width = max(len(name) for name in table)
    blocks = min(t.shape[1] for t in table.values())
    head = " ".join(f"{f'{b * args.block}-{(b + 1) * args.block - 1}':>14}" for b in range(blocks))
    print(f"{'trials':<{width}} {head} {'all':>14}")
    for name, t in table.items():
        cells = " ".join(f"{t[:, b].mean():7.1f} ({t[:, b].std():4.1f})" for b in range(blocks))
        whole = t[:, :blocks].mean(axis=1)
        print(f"{name:<{width}} {cells} {whole.mean():7.1f} ({whole.std():4.1f})   runs: {len(t)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
