"""docs/figures/robot-link-time.png: time to goal per trial over the robot link and in the arena, side by side.

Each curve is the mean over its histories' runs of the time to goal, per trial, smoothed by a
centred moving mean of --window trials; the shaded band is the runs' range of the smoothed curves.

Usage: .venv/bin/python reproduce/robot/link_figure.py --link L1.h5 L2.h5 ... --sim S1.h5 S2.h5 ...
       [--window 9] [-o docs/figures/robot-link-time.png] [--title TEXT] [--labels A,B]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np


def smoothed(paths: list[str], window: int) -> np.ndarray:
    """``(runs, trials)``: each run's time to goal, a centred moving mean of ``window`` trials."""
    from ncs_des.history.reader import trials  # lazy: --help answers without h5py

    rows = np.vstack([trials(p, "time_to_goal") for p in paths])
    kernel = np.ones(window) / window
    return np.vstack([np.convolve(np.pad(r, window // 2, mode="edge"), kernel, mode="valid") for r in rows])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--link", nargs="+", required=True, help="histories of the runs over the link")
    parser.add_argument("--sim", nargs="+", required=True, help="histories of the same runs in the arena")
    parser.add_argument("--window", type=int, default=9, help="trials of the moving mean (odd)")
    parser.add_argument("-o", default="docs/figures/robot-link-time.png")
    parser.add_argument("--labels", default="over the link,arena", help="the two curves' names (--link's, --sim's)")
    parser.add_argument("--title", default="Phototaxis over the robot link (--speed 10) and in the arena, 5 runs each")
    args = parser.parse_args(argv)
    import matplotlib  # lazy: as above

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # lazy: after the backend is chosen

    fig, ax = plt.subplots(figsize=(8, 4.5))
    first, second = args.labels.split(",")
    for label, paths, colour in ((first, args.link, "tab:red"), (second, args.sim, "tab:blue")):
        runs = smoothed(paths, args.window)
        x = np.arange(runs.shape[1])
        ax.plot(x, runs.mean(axis=0), color=colour, label=f"{label} (mean of {len(runs)} runs)")
        ax.fill_between(x, runs.min(axis=0), runs.max(axis=0), color=colour, alpha=0.15)
    ax.set_xlabel("trial")
    ax.set_ylabel(f"time to goal, s ({args.window}-trial moving mean)")
    ax.set_title(args.title, fontsize=10)
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(args.o, dpi=110)
    print(f"wrote {args.o}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
