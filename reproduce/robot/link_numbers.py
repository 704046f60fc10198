"""Learning over the link against pure simulation: per-block mean time to goal of
phototaxis histories over the link (world kind robot) and in the arena, side by
side, and the link's overruns and stale samples per trial.

Usage: .venv/bin/python reproduce/robot/link_numbers.py --link L1.h5 ... --sim S1.h5 ... [--block 20]
(reproduce/robot/link_learning.sh runs the histories and this).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np


def per_run(paths: list[str], key: str) -> np.ndarray:
    """``(runs, trials)`` of ``trials/<key>`` of run 0 of each history."""
    import h5py  # lazy: --help answers without it

    rows = []
    for path in paths:
        with h5py.File(path, "r") as f:
            rows.append(np.asarray(f["runs/0/trials"][key][:], dtype=np.float64))
    n = min(len(r) for r in rows)
    return np.array([r[:n] for r in rows])


def blocks(values: np.ndarray, size: int) -> list[tuple[int, int, float, float]]:
    """``(first, last, mean, sd of the run means)`` of each block of ``size`` trials."""
    out = []
    for start in range(0, values.shape[1], size):
        chunk = values[:, start:start + size]
        means = chunk.mean(axis=1)
        out.append((start, start + chunk.shape[1] - 1, float(means.mean()), float(means.std(ddof=1))
                    if len(means) > 1 else 0.0))  # fmt: skip
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--link", nargs="+", required=True, help="histories of phototaxis over the link")
    parser.add_argument("--sim", nargs="+", required=True, help="histories of phototaxis in the arena")
    parser.add_argument("--block", type=int, default=20, help="trials per block (default 20)")
    parser.add_argument("--speed", default="?", help="the robot's --speed (for the header)")
    args = parser.parse_args(argv)
    link, sim = per_run(args.link, "time_to_goal"), per_run(args.sim, "time_to_goal")
    print(f"# reproduce/robot/link_learning.sh (reproduce/robot/link_numbers.py): phototaxis over the link at "
          f"--speed {args.speed} ({len(args.link)} runs) against the arena ({len(args.sim)} runs)")
    print(f"# per-{args.block}-trial block: mean over runs of each run's mean time to goal, s (sd of the run means)")
    print(f"{'trials':>9} {'link':>16} {'simulation':>16} {'link - sim':>11} {'noise (pooled sd)':>18}")
    for (a, b, lm, ls), (_, _, sm, ss) in zip(blocks(link, args.block), blocks(sim, args.block), strict=False):
        pooled = float(np.sqrt((ls**2 + ss**2) / 2))
        print(f"{a:>4}-{b:<4} {lm:>8.1f} ({ls:>5.1f}) {sm:>8.1f} ({ss:>5.1f}) {lm - sm:>+11.1f} {pooled:>18.1f}")
    reached = per_run(args.link, "reached").mean(), per_run(args.sim, "reached").mean()
    print(f"whole run: link {link.mean():.1f} s, simulation {sim.mean():.1f} s per trial; "
          f"goal reached: link {reached[0]:.1%}, sim {reached[1]:.1%}")
    over, stale = per_run(args.link, "overruns"), per_run(args.link, "stale_samples")
    samples = per_run(args.link, "samples")
    print(f"overruns per trial: mean {over.mean():.2f}, median {np.median(over):.0f}, max {over.max():.0f}; "
          f"{over.sum() / max(samples.sum(), 1):.2%} of the samples")
    print(f"stale samples per trial: mean {stale.mean():.2f}, max {stale.max():.0f}; "
          f"{stale.sum() / max(samples.sum(), 1):.2%} of the samples")
    print("overruns per trial by block: " + ", ".join(f"{a}-{b} {m:.2f}" for a, b, m, _ in blocks(over, args.block)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
